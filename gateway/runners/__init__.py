"""Runners: the only code that moves frames between cores and a bus, in real or simulated time."""
