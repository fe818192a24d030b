# yaml-language-server: $schema=../../docs/schema/experiment.json
# A few seconds: the guiding task at its defaults with 60 s trials, a short predictor training,
# the three learners of the paper (4.2) and the two references on 2 seeds.
# `mlrl render configs/guiding/smoke.yaml --seed 0 --out smoke.gif` animates one 60 s trial;
# `mlrl train configs/guiding/smoke.yaml` runs the experiment end to end.
name: guiding-smoke
task:
  kind: guiding
  time_limit: 60.0
seeds: 2
trials: 4
seeds_per_unit: 1
summary_window: 2
predictor:
  training_time: 600.0          # 10 simulated minutes instead of the paper's 10 hours
learners:
  # the bins of configs/guiding/paper.yaml (its comments give the rule): layer 1, the neck and
  # where the guided robot and the cage are on the image (coarse); layer 2, also which way the
  # guided robot faces and the predictor's output
  sarsa1:
    kind: td
    layers:
      - {inputs: {neck: 3, guided_u: 5, cage_u: 5}}
  sarsa2:
    kind: td
    layers:
      - {inputs: {neck: 3, guided_u: 5, cage_u: 5, guided_cos: 3, guided_sin: 3, predicted: 3}}
  mlrl:
    kind: td
    layers:
      - {inputs: {neck: 3, guided_u: 5, cage_u: 5}}
      - {inputs: {neck: 3, guided_u: 5, cage_u: 5, guided_cos: 3, guided_sin: 3, predicted: 3}}
  oracle: {kind: reference, target: oracle}
  random: {kind: reference, target: random}
