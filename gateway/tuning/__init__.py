"""`lashgate tune`: a compensator's parameters searched over the bench's case library."""
