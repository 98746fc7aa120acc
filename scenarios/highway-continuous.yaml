# The default world with direct control: acceleration [m/s^2] and steering [rad].
name: highway-continuous
description: Default highway with continuous acceleration and steering
backend: highway
road:
  env_id: highway-fast-v0
  lanes: 3
  vehicles: 20
  density: 1.0
  duration_s: 30
  simulation_hz: 5
  decision_hz: 5
action:
  space: continuous
  acceleration_range_mps2: [-5.0, 5.0]
  steering_range_rad: [-0.3, 0.3]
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
seeds:
  train: {start: 0, count: 10000}
  eval: {start: 100000, count: 1000}
  validation: {start: 200000, count: 1000}   # tuning (select, thresholds): never train or eval
