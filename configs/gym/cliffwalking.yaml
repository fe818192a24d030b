# yaml-language-server: $schema=../../docs/schema/experiment.json
# Sutton & Barto's cliff walking (Example 6.6, Fig. 6.4) on Gymnasium's CliffWalking-v1:
# SARSA and Q-learning with the book's parameters (epsilon 0.1, alpha 0.5, gamma 1, tables
# starting at 0), and MLRL with a coarse layer (the column alone) beside the full one.
# `mlrl train configs/gym/cliffwalking.yaml && mlrl plot results/gym-cliffwalking`
name: gym-cliffwalking
task:
  kind: gymnasium
  id: CliffWalking-v1
  observation: {row: 4, col: 12}       # s = 12 row + col (Gymnasium's layout)
  success: {ending: terminated, min_return: -17}   # the goal, no slower than the safe path
seeds: 100
trials: 500                            # episodes per seed
summary_window: 100
seeds_per_unit: 50
learners:
  sarsa:
    kind: td
    target: sarsa
    epsilon: 0.1
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {row: 4, col: 12}, step_size: 0.5}
  q_learning:
    kind: td
    target: q_learning
    epsilon: 0.1
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {row: 4, col: 12}, step_size: 0.5}
  mlrl:
    kind: td
    target: sarsa
    epsilon: 0.1
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {col: 12}, step_size: 0.05}       # coarse: the column alone
      - {inputs: {row: 4, col: 12}, step_size: 0.45}   # full; step sizes sum to the book's 0.5
