# yaml-language-server: $schema=../../docs/schema/experiment.json
# A few seconds: every learner of paper.yaml on 4 seeds for 400 trials.
name: capture-smoke
task:
  kind: capture
  agent_var: 0.0225
seeds: 4
trials: 400
dominance_snapshots: [25, 50, 100, 200, 400]
dominance_maps: [100, 400]
summary_window: 100
seeds_per_unit: 2
learners:
  sarsa1:
    kind: td
    layers:
      - {inputs: {x: 4, y: 100}}
  sarsa2:
    kind: td
    layers:
      - {inputs: {x: 4, y: 100, ydot: 2}}
  mlrl:
    kind: td
    layers:
      - {inputs: {x: 4, y: 100}}
      - {inputs: {x: 4, y: 100, ydot: 2}}
  reference1: {kind: reference, target: position}
  reference2: {kind: reference, target: position_plus_mean_step}
  optimal_full: {kind: reference, target: optimal_full}
  optimal_belief: {kind: reference, target: optimal_belief}
