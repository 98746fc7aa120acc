# A dense 4-lane highway like highway-v0: 50 vehicles for 40 s, 15 Hz physics.
name: highway-dense
description: Dense traffic - 4-lane highway, 50 vehicles, 40 s, 15 Hz physics
backend: highway
road:
  env_id: highway-v0
  lanes: 4
  vehicles: 50
  density: 1.0
  duration_s: 40
  simulation_hz: 15
  decision_hz: 1
action:
  space: discrete_meta
  target_speeds_mps: [20, 25, 30]
sensor:
  type: kinematics
  vehicles: 5
  range_m: 60
  position_noise_m: 0.5
  velocity_noise_mps: 0.3
  dropout: 0.05
  latency_steps: 0
expert:                     # the privileged planner (sees every vehicle and its intentions)
  budget:                   # compute budget: the cost/quality knob (benchmarks/expert_budget.py)
    horizon_s: 8            # look-ahead [s]
    step_s: 0.25            # prediction resolution [s]
    depth: 3                # meta-actions planned ahead: 5**depth candidates
  decision_margin: 0.1      # keep IDLE unless another action is this much cheaper: decisive, imitable labels
dagger:                     # a smaller budget than the default: a dense episode costs about 8x a default one
  demo_episodes: 20
  rounds: 3
  episodes_per_round: 10
  eval_episodes: 20
seeds:
  train: {start: 0, count: 10000}
  eval: {start: 100000, count: 1000}
  validation: {start: 200000, count: 1000}   # tuning (select, thresholds): never train or eval
