"""The analysis and figure layer: reads results folders, never runs an experiment.

load (folder -> arrays) -> stats (small functions over {learner: scores[seed, ...]}) ->
figures (one function per figure) / summary (tables) -> draw (`mlrl plot`) and
claims + report (`mlrl report`).
"""
