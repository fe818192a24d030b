# The paper's guiding experiment (sections 3.2, 4.2): SARSA1, SARSA2 and MLRL with the capture
# task's learning parameters (alpha 0.08, epsilon 0.05, gamma 0.95 per second, b 0.007), each
# primitive discounted by gamma ** dt (eq. 14). The world is the spec's (configs/guiding/world.yaml
# lists every field). Budget: 3 learners x 10 seeds x 200 trials of up to 300 simulated seconds,
# about 1.8 million simulated seconds: roughly 15 minutes on 2 cores, after the predictor's
# 10 simulated hours (about 20 s, once; cached under results/.artefacts).
name: guiding-paper
task:
  kind: guiding
seeds: 10
trials: 200
seeds_per_unit: 1
summary_window: 50
predictor:
  # mesh over where the guided robot is in view, which way it faces, and where the cage is
  inputs: {guided_u: 6, guided_cos: 5, guided_sin: 5, cage_u: 4}
  training_time: 36000      # 10 hours (paper)
  training_primitives: [0, 1, 2, 3, 4]
  output_range: 0.2
learners:
  # image quantities have one bin for 'not detected' among their bins
  sarsa1:                   # layer 1 alone: coarse, where the robot and the cage are in view
    kind: td
    target: sarsa
    epsilon: 0.05
    gamma: 0.95
    bias: 0.007
    layers:
      - {inputs: {guided_u: 5, cage_u: 5}, weight: 1.0, step_size: 0.08}
  sarsa2:                   # layer 2 alone: plus the robot's direction and the predictor's output
    kind: td
    target: sarsa
    epsilon: 0.05
    gamma: 0.95
    bias: 0.007
    layers:
      - {inputs: {guided_u: 5, cage_u: 5, guided_cos: 3, guided_sin: 3, predicted: 3}, weight: 1.0, step_size: 0.08}
  mlrl:                     # both
    kind: td
    target: sarsa
    epsilon: 0.05
    gamma: 0.95
    bias: 0.007
    layers:
      - {inputs: {guided_u: 5, cage_u: 5}, weight: 1.0, step_size: 0.08}
      - {inputs: {guided_u: 5, cage_u: 5, guided_cos: 3, guided_sin: 3, predicted: 3}, weight: 1.0, step_size: 0.08}
