"""The MLRL learner: knows nothing of tasks, files or the CLI."""
