# A few seconds: the guiding task at its defaults, short trials, a couple of seeds.
# `mlrl render configs/guiding/smoke.yaml --seed 0 --out smoke.gif` animates one 60 s trial.
name: guiding-smoke
task:
  kind: guiding
  time_limit: 60.0
seeds: 2
trials: 5
learners:
  sarsa1:
    kind: td
    layers:
      - {inputs: {guided_u: 5, cage_u: 5}}
