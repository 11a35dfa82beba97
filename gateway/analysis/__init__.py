"""Linear analysis of the configured loops: describing-function limit-cycle prediction (docs/algorithms.md §5)."""
