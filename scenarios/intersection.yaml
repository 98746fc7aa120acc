# A four-way junction: turn left across both flows to the west exit, yielding to whoever has priority.
name: intersection
description: Intersection - a left turn through a priority junction; slow speeds (0/4.5/9 m/s targets)
backend: highway
road:
  env_id: intersection-v2     # highway-env's default destination o1: a left turn from the south arm
  duration_s: 13
  simulation_hz: 15
  decision_hz: 1
  # The fast engine drives it identically (22/22 seeds, benchmarks/sim_throughput.py --scenarios
  # intersection --verify-seeds 20) but no faster (0.80x stock on a loaded machine): it leaves
  # highway-env's RegulatedRoad stock, so only its vehicles and network are swapped.
  engine: stock
action:
  space: discrete_meta
  target_speeds_mps: [0, 4.5, 9]
sensor:
  type: kinematics
  vehicles: 5
  range_m: 40
  position_noise_m: 0.3
  velocity_noise_mps: 0.2
  dropout: 0.05
  latency_steps: 0
expert:                     # the privileged planner (sees every vehicle and its intentions)
  frame: paths              # every vehicle along its own lane chain: curved turns, crossing paths
  right_of_way: priority    # highway-env's RegulatedRoad: the lower-priority lane yields
  budget:
    horizon_s: 8
    step_s: 0.25
    depth: 3
seeds:
  train: {start: 0, count: 10000}
  eval: {start: 100000, count: 1000}
  validation: {start: 200000, count: 1000}   # tuning (select, thresholds): never train or eval
