# yaml-language-server: $schema=../../docs/schema/experiment.json
# The paper's guiding experiment (sections 3.2, 4.2): SARSA1, SARSA2 and MLRL with the capture
# task's learning parameters (alpha 0.08, epsilon 0.05, gamma 0.95 per second, b 0.007), each
# primitive discounted by gamma ** dt (eq. 14), beside the references of references.yaml
# (oracle: the upper bound of what the primitives allow; random: the floor), run there. The
# world is the calibrated one (configs/guiding/world.yaml lists every field; calibration.yaml
# shows the calibration, on the references only).
#
# The inputs, by a rule fixed before any learner was run (issue 9), over Table 2's quantities
# (self: neck; other robot: centre, cos, sin; cage: centre, corners):
# - layer 1, coarse: where each thing is, one quantity per target of Table 2: the neck (3 bins)
#   and the horizontal centres of the guided robot and of the cage (5 bins each, one of them
#   'not detected'): 75 observation cells;
# - layer 2: layer 1's quantities and what Table 2 adds of the other robot, its rotation (cos,
#   sin: 3 bins each, one 'not detected'), plus the predictor's output of its velocity
#   ('predicted', 3 bins: left, still, right), as the capture task's second layer adds ydot to
#   (x, y): 2,025 cells;
# - the cage's corners in neither: each would multiply layer 2's cells by 3 (6,075 cells x 8
#   actions), beyond what the trial budget visits;
# - SARSA1 is layer 1 alone, SARSA2 layer 2 alone, MLRL both (Q = Q1 + Q2 + b).
#
# Budget: 20 seeds x 400 trials of up to 300 simulated seconds for each of the three learners,
# about 40 minutes on 2 cores. The run goes on where the learners stop rising (issue 22): each
# step continues every unit from its saved agent, e.g.
#   mlrl train configs/guiding/paper.yaml --set trials=1000
# The references are flat by construction and run once, in references.yaml (Fig. 8 and the
# report draw them from there).
name: guiding-paper
task:
  kind: guiding
seeds: 20
trials: 400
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
  sarsa2:
    kind: td
    target: sarsa
    epsilon: 0.05
    gamma: 0.95
    bias: 0.007
    layers:
      - {inputs: {neck: 3, guided_u: 5, cage_u: 5, guided_cos: 3, guided_sin: 3, predicted: 3}, weight: 1.0, step_size: 0.08}
  mlrl:
    kind: td
    target: sarsa
    epsilon: 0.05
    gamma: 0.95
    bias: 0.007
    layers:
      - {inputs: {neck: 3, guided_u: 5, cage_u: 5}, weight: 1.0, step_size: 0.08}
      - {inputs: {neck: 3, guided_u: 5, cage_u: 5, guided_cos: 3, guided_sin: 3, predicted: 3}, weight: 1.0, step_size: 0.08}
