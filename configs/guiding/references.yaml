# yaml-language-server: $schema=../../docs/schema/experiment.json
# The guiding task's references alone (issue 9), the counterparts of the capture task's
# References 1 and 2: `oracle` herds by the simulator's true poses (which no learner sees),
# choosing one of the primitives A0 ... A7 per decision: the upper bound of what the primitives
# allow, as far as a hand-made controller finds it; `random` takes uniformly random primitives:
# the floor. The world (configs/guiding/world.yaml) was calibrated on these two only: the oracle
# must succeed in >= 85% of trials and random in <= 5%. 20 seeds x 10 trials = 200 trials each,
# under a minute on 2 cores.
name: guiding-references
task:
  kind: guiding
seeds: 20
trials: 10
seeds_per_unit: 1
summary_window: 10
learners:
  oracle: {kind: reference, target: oracle}
  random: {kind: reference, target: random}
