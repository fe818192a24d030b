# yaml-language-server: $schema=../../docs/schema/experiment.json
# How far the guiding learners go (issue 9, item 5): SARSA1 and MLRL of paper.yaml, the same
# world, predictor, inputs and parameters, run for 1,000 trials instead of 400, to see whether
# the best learner stops rising and whether the comparison of paper.yaml changes. SARSA2
# (flat near 0.03 in paper.yaml) and the references (flat: oracle 0.93, random 0) are left out
# to keep the run to about half an hour of both cores; the first 400 trials of each seed are
# those of paper.yaml (a trial's draws depend on its seed and trial only).
#
#   mlrl train configs/guiding/long.yaml && mlrl plot results/guiding-long
name: guiding-long
task:
  kind: guiding
seeds: 20
trials: 1000
seeds_per_unit: 1
summary_window: 50
predictor:
  # mesh over where the guided robot is in view, which way it faces, and where the cage is
  inputs: {guided_u: 6, guided_cos: 5, guided_sin: 5, cage_u: 4}
  training_time: 36000      # 10 hours (paper)
  training_primitives: [0, 1, 2, 3, 4]
  output_range: 0.2
learners:
  sarsa1:
    kind: td
    target: sarsa
    epsilon: 0.05
    gamma: 0.95
    bias: 0.007
    layers:
      - {inputs: {neck: 3, guided_u: 5, cage_u: 5}, weight: 1.0, step_size: 0.08}
  mlrl:
    kind: td
    target: sarsa
    epsilon: 0.05
    gamma: 0.95
    bias: 0.007
    layers:
      - {inputs: {neck: 3, guided_u: 5, cage_u: 5}, weight: 1.0, step_size: 0.08}
      - {inputs: {neck: 3, guided_u: 5, cage_u: 5, guided_cos: 3, guided_sin: 3, predicted: 3}, weight: 1.0, step_size: 0.08}
