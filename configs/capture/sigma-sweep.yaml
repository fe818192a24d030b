# yaml-language-server: $schema=../../docs/schema/sweep.json
# sigma^2 from well below to the paper's literal 0.15: all five learners, 100 seeds each.
# `mlrl sweep configs/capture/sigma-sweep.yaml` writes results/capture-sigma-sweep/.
name: capture-sigma-sweep
base: paper.yaml
grid:
  task.agent_var: [0.01, 0.0225, 0.05, 0.1, 0.15]
learners: [sarsa1, sarsa2, mlrl, reference1, reference2, optimal_full, optimal_belief]
seeds: 100
