# A two-lane roundabout: enter, yield to circulating traffic, leave by the assigned exit.
name: roundabout
description: Roundabout - enter, give way, exit; slow speeds (0/8/16 m/s targets)
backend: highway
road:
  env_id: roundabout-v1
  duration_s: 11
  simulation_hz: 15
  decision_hz: 1
action:
  space: discrete_meta
  target_speeds_mps: [0, 8, 16]
sensor:
  type: kinematics
  vehicles: 5
  range_m: 40
  position_noise_m: 0.3
  velocity_noise_mps: 0.2
  dropout: 0.05
  latency_steps: 0
expert:                     # the privileged planner (sees every vehicle and its intentions)
  frame: paths              # every vehicle along its own lane chain: a vehicle ahead on the ring is ahead
  budget:                   # compute budget: the cost/quality knob (benchmarks/expert_budget.py)
    horizon_s: 8            # look-ahead [s]
    step_s: 0.25            # prediction resolution [s]
    depth: 3                # meta-actions planned ahead: 5**depth candidates
seeds:
  train: {start: 0, count: 10000}
  eval: {start: 100000, count: 1000}
  validation: {start: 200000, count: 1000}   # tuning (select, thresholds): never train or eval
