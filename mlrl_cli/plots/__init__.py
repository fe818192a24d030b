"""The figure kit: what every task kind's figures, tables and claims are made of. Knows no task
kind; reads results folders (through mlrl_cli.results), never runs an experiment.

load (a folder's trials, read by parts: rows -> [seed, trial] grids of a part -> runs: each
learner's seeds reduced to per-seed rates and per-trial sums) -> stats (small functions over
{learner: scores[seed, ...]}) -> figures (style, learning curves, the sweep figure) / tables
(statistics, formats, markdown) / verdicts (judging a claim). A kind's own figures, claims and report part are in
tasks/<kind>/; mlrl_cli.analysis puts them together for `mlrl plot` and `mlrl report`.
"""
