# A 6-lane highway with an exit: the ego starts in the leftmost lane and its route leaves by the exit.
# The exit lane (index 6 of segment 1->2) exists only from 400 m to 500 m, right of the slowest lane,
# and leads onto the ramp 2->exit; the traffic goes on to the road's end, slower lane by lane
# (speed limits 26 - 3.4 k m/s in lane k). Taking the exit is measured: the `destination` event and
# column; driving on past it is an `off_route` event, after which progress stops counting; the end of
# the exit ramp (235 m) is `task_end` (arrived). 30 s: time to reach the ramp's end at the lanes' speeds.
name: exit
description: Highway exit - 6 lanes, reach the exit lane at 400-500 m from the leftmost lane
backend: highway
road:
  env_id: exit-v1
  ego_destination: exit     # a node of the road network: the ego's route (plan_route_to at reset)
  duration_s: 30
  simulation_hz: 5
  decision_hz: 1
action:
  space: discrete_meta
  target_speeds_mps: [10, 15, 20, 25, 30]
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
