"""The capture task (paper, 3.1)."""
