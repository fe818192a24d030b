"""Experiments: units of work, their runs, and the executors that run them."""
