# yaml-language-server: $schema=../../docs/schema/experiment.json
# MountainCar-v0 (Box observation: position, velocity; 3 actions; -1 a step, 200-step limit):
# one fine layer against MLRL with a coarse and a fine layer over position and velocity.
# A truncated episode (the limit) bootstraps; reaching the flag terminates.
# `mlrl train configs/gym/mountaincar.yaml && mlrl plot results/gym-mountaincar` (a few minutes)
name: gym-mountaincar
task:
  kind: gymnasium
  id: MountainCar-v0
  observation:                          # the space's bounds, each element binned twice
    position: {dim: 0}
    velocity: {dim: 1}
    position_coarse: {dim: 0}
    velocity_coarse: {dim: 1}
  success: {ending: terminated}         # the flag reached within the limit
seeds: 10
trials: 500                             # episodes per seed
summary_window: 50
seeds_per_unit: 5
learners:
  fine:
    kind: td
    target: sarsa
    epsilon: 0.0                        # tables start at 0 with rewards -1: optimistic enough
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {position: 24, velocity: 24}, step_size: 0.2}
  mlrl:
    kind: td
    target: sarsa
    epsilon: 0.0
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {position_coarse: 6, velocity_coarse: 6}, step_size: 0.1}
      - {inputs: {position: 24, velocity: 24}, step_size: 0.1}
