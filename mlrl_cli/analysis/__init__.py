"""The analysis layer: result folders to figures, tables and the reproduction report, each task
kind's part found through the registry. Reads results, never runs an experiment."""
