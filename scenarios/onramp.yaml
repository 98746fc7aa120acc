# The ego on an on-ramp: it must merge into a stream of main-road traffic before its acceleration lane
# ends at an obstacle (drive-il's own drive-il/onramp-v0: highway-env's generic merge road, the ego
# started on the ramp j->k, a stream with 0.7-1.7 s gaps in the lane beside the acceleration lane).
# The episode ends once the ego is past the merge (x > 390 m).
name: onramp
description: On-ramp - the ego merges from the ramp into a 2-lane highway's traffic
backend: highway
road:
  env_id: drive-il/onramp-v0
  ego_destination: d        # the main road's far end: the route leaves the ramp for the main road
  duration_s: 20
  simulation_hz: 15
  decision_hz: 1
action:
  space: discrete_meta
  target_speeds_mps: [0, 10, 20, 30]   # down to a stop: no gap, wait at the acceleration lane's end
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
