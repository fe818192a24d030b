# yaml-language-server: $schema=../../docs/schema/experiment.json
# Acrobot-v1 (Box observation: cos and sin of both joint angles and both angular velocities;
# 3 torques; -1 a step until the tip swings above the bar; 500-step limit) with tile coding.
# Sutton (1996) learned it with tilings over subsets of the state variables summed and updated
# by one TD error: MLRL's layers. Here one layer of 8 tilings over all six elements, against MLRL
# with a layer per link (its angle and velocity, 8 tilings each) beside that full one.
# `mlrl train configs/gym/acrobot-tiles.yaml && mlrl plot results/gym-acrobot-tiles`
name: gym-acrobot-tiles
task:
  kind: gymnasium
  id: Acrobot-v1
  observation:
    cos1: {dim: 0}
    sin1: {dim: 1}
    cos2: {dim: 2}
    sin2: {dim: 3}
    vel1: {dim: 4, low: -6.0, high: 6.0}     # rad/s; the space allows +-4 pi, rarely reached
    vel2: {dim: 5, low: -12.0, high: 12.0}   # rad/s; the space allows +-9 pi
  success: {ending: terminated}               # the tip above the bar within the limit
seeds: 10
trials: 200                                   # episodes per seed
summary_window: 50
seeds_per_unit: 5
learners:
  full_tiles:
    kind: td
    target: sarsa
    epsilon: 0.0
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {cos1: 4, sin1: 4, cos2: 4, sin2: 4, vel1: 4, vel2: 4}, tilings: 8, step_size: 0.5}
  mlrl_tiles:
    kind: td
    target: sarsa
    epsilon: 0.0
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {cos1: 4, sin1: 4, vel1: 4}, tilings: 8, step_size: 0.1}
      - {inputs: {cos2: 4, sin2: 4, vel2: 4}, tilings: 8, step_size: 0.1}
      - {inputs: {cos1: 4, sin1: 4, cos2: 4, sin2: 4, vel1: 4, vel2: 4}, tilings: 8, step_size: 0.3}
  table:
    kind: td
    target: sarsa
    epsilon: 0.0
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {cos1: 4, sin1: 4, cos2: 4, sin2: 4, vel1: 4, vel2: 4}, step_size: 0.5}
