# yaml-language-server: $schema=../../docs/schema/sweep.json
# A few seconds: two values of sigma^2, the smoke config's learners and seeds.
name: capture-smoke-sweep
base: smoke.yaml
grid:
  task.agent_var: [0.0225, 0.15]
