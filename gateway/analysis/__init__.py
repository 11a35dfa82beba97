"""Linear analysis of the configured loops: describing-function limit-cycle prediction (ALGORITHMS.md §5)."""
