"""The lock-step bench: scenarios from the papers, scored on the backlash plant and a zero-play twin."""
