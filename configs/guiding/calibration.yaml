# yaml-language-server: $schema=../../docs/schema/sweep.json
# The world's calibration (issue 9): the references of configs/guiding/references.yaml across
# the flee reach (guided.approach_radius, body to body), the lever of guidability. The default
# (0.3 m) is the smallest reach on this grid where the true-state oracle succeeds in >= 85% of
# trials while random primitives stay <= 5%; below the 0.2 m IR range, the IR avoidance (which
# outranks the flee flow) masks the flow. Only references are run here: the learners' results
# never entered the choice. Measured (2026-12-13): the oracle succeeded in 2, 7, 135, 185, 176
# and 176 of 200 trials at the six reaches, in 53.7 s on average at 0.3 m; random in 0 of 200 at
# each. About 6 minutes on 2 cores: mlrl sweep configs/guiding/calibration.yaml
name: guiding-calibration
base: references.yaml
grid:
  task.guided.approach_radius: [0.15, 0.2, 0.25, 0.3, 0.35, 0.4]
