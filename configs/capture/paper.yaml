# yaml-language-server: $schema=../../docs/schema/experiment.json
# The paper's capture experiment (section 3.1), with the spec's defaults and sigma^2 = 0.15 as
# the paper writes it. `mlrl train configs/capture/paper.yaml` writes results/capture-paper/.
name: capture-paper
task:
  kind: capture
  sight_radius: 5.0        # L (choice)
  steps_per_trial: 10      # T (choice)
  capture_radius: 0.1      # R (paper)
  robot_step: 0.2          # Delta (paper)
  agent_mean_step: 0.2     # u (paper)
  agent_var: 0.15          # sigma^2 (paper, read literally)
  ydot_max: 1.0            # only used with more than 2 ydot bins (choice)
seeds: 100                 # seeds 0 ... 99 (paper: 100 runs)
trials: 20000              # per run (paper)
dominance_snapshots: [50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000]   # log grid: D1 against trials
dominance_maps: [2000, 20000]      # Fig. 7's early and late maps (spec)
summary_window: 2000
learners:
  sarsa1:                  # one layer on (x, y)
    kind: td
    target: sarsa
    epsilon: 0.05
    gamma: 0.95
    bias: 0.007
    layers:
      - {inputs: {x: 4, y: 100}, weight: 1.0, step_size: 0.08}
  sarsa2:                  # one layer on (x, y, ydot)
    kind: td
    target: sarsa
    epsilon: 0.05
    gamma: 0.95
    bias: 0.007
    layers:
      - {inputs: {x: 4, y: 100, ydot: 2}, weight: 1.0, step_size: 0.08}
  mlrl:                    # both layers, Q = Q1 + Q2 + 0.007 (paper)
    kind: td
    target: sarsa
    epsilon: 0.05
    gamma: 0.95
    bias: 0.007
    layers:
      - {inputs: {x: 4, y: 100}, weight: 1.0, step_size: 0.08}
      - {inputs: {x: 4, y: 100, ydot: 2}, weight: 1.0, step_size: 0.08}
  reference1: {kind: reference, target: position}                  # aims at y_t
  reference2: {kind: reference, target: position_plus_mean_step}   # aims at y_t + s_t u
  optimal_full: {kind: reference, target: optimal_full}      # the best policy told s_t (DP)
  optimal_belief: {kind: reference, target: optimal_belief}  # the best on the observations (DP)
