"""Tasks: the capture task and the guiding task."""
