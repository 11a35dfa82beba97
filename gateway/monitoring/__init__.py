"""Watching a bus: what the frames say, per axis (sans-I/O)."""
