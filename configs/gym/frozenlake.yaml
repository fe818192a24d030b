# yaml-language-server: $schema=../../docs/schema/experiment.json
# FrozenLake-v1, the slippery 4x4 lake (Discrete(16) observation, s = 4 row + col; 4 actions;
# reward 1 at the goal, 0 elsewhere; a hole ends the episode; 100-step limit).
# `mlrl train configs/gym/frozenlake.yaml && mlrl plot results/gym-frozenlake`
name: gym-frozenlake
task:
  kind: gymnasium
  id: FrozenLake-v1
  kwargs: {map_name: 4x4, is_slippery: true}
  observation: {row: 4, col: 4}
  success: {ending: terminated, min_return: 1.0}    # the goal, not a hole
seeds: 20
trials: 1000                            # episodes per seed
summary_window: 100
seeds_per_unit: 10
learners:
  sarsa:
    kind: td
    target: sarsa
    epsilon: 0.1
    gamma: 0.99
    bias: 0.0
    layers:
      - {inputs: {row: 4, col: 4}, step_size: 0.1}
  q_learning:
    kind: td
    target: q_learning
    epsilon: 0.1
    gamma: 0.99
    bias: 0.0
    layers:
      - {inputs: {row: 4, col: 4}, step_size: 0.1}
  mlrl:
    kind: td
    target: sarsa
    epsilon: 0.1
    gamma: 0.99
    bias: 0.0
    layers:
      - {inputs: {row: 4}, step_size: 0.05}
      - {inputs: {row: 4, col: 4}, step_size: 0.05}
