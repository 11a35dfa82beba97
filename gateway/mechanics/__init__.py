"""Formulas of the mechanics shared by the emulator's truth and the gateway's belief (no state, no I/O)."""
