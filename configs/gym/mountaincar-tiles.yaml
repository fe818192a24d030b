# yaml-language-server: $schema=../../docs/schema/experiment.json
# Sutton & Barto's mountain car (Example 10.1, Fig. 10.2) on MountainCar-v0 without its 200-step
# limit: semi-gradient SARSA with tile coding, 8 tilings of 8 x 8 tiles over position and
# velocity, step size 0.5 (alpha = 0.5/8 a tiling), epsilon 0, gamma 1, values starting at 0
# (optimistic: every reward is -1), 100 runs of 500 episodes. Beside it MLRL, a coarse tiled
# layer (4 x 4) added to the same fine one, and a single untiled table.
# `mlrl train configs/gym/mountaincar-tiles.yaml && mlrl plot results/gym-mountaincar-tiles`
# (docs/gymnasium.md gives its runtime and numbers; --set seeds=10 for a first look)
name: gym-mountaincar-tiles
task:
  kind: gymnasium
  id: MountainCar-v0
  max_episode_steps: 100000             # the book has no limit: a cap no episode reaches
  observation:                          # the space's bounds, each element binned twice
    position: {dim: 0}
    velocity: {dim: 1}
    position_coarse: {dim: 0}
    velocity_coarse: {dim: 1}
  success: {ending: terminated}         # the flag reached
seeds: 100
trials: 500                             # episodes per seed
summary_window: 400                     # the last 400: episodes 101-500, the book's level
seeds_per_unit: 50
learners:
  sarsa_tiles:                          # the book's learner
    kind: td
    target: sarsa
    epsilon: 0.0
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {position: 8, velocity: 8}, tilings: 8, step_size: 0.5}
  mlrl_tiles:
    kind: td
    target: sarsa
    epsilon: 0.0
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {position_coarse: 4, velocity_coarse: 4}, tilings: 8, step_size: 0.25}
      - {inputs: {position: 8, velocity: 8}, tilings: 8, step_size: 0.25}   # steps sum to 0.5
  table:                                # one untiled table of about the tiles' memory (576
    kind: td                            # cells, the tiles' 8 x 9 x 9 = 648), the same step on Q
    target: sarsa
    epsilon: 0.0
    gamma: 1.0
    bias: 0.0
    layers:
      - {inputs: {position: 24, velocity: 24}, step_size: 0.5}
