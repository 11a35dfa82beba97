"""lashgate identify: a guarded identification routine (excitation, recording, estimation)."""
