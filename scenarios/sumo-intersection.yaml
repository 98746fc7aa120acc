# SUMO: a 4-arm priority junction (major road W-E with the right of way, minor road N-S yields), traffic
# on every crossing route; the ego drives the major road through the junction. Built from plain XML.
name: sumo-intersection
description: SUMO - a 4-arm priority junction with crossing and turning traffic, the ego on the major road, 30 s
backend: sumo
sumo:
  network: sumo/intersection.nod.xml
  edges: sumo/intersection.edg.xml
  routes: [sumo/intersection.rou.xml]
  internal_lanes: true              # vehicles cross the junction on its internal lanes, so crossing paths meet
  step_length_s: 0.1
  seed: 0
  duration_s: 30
  decision_hz: 1
  collision_action: warn
  ego:
    route: [WC, CE]
    vtype: ego
    depart_time_s: 80
    depart_pos: "100"
    depart_lane: free
    depart_speed: desired
action:
  space: discrete_meta
  target_speeds_mps: [0, 5, 10, 16.67]   # down to a stop: a left-turner waits in the lane ahead
sensor:
  type: kinematics
  vehicles: 5
  range_m: 60
  position_noise_m: 0.5
  velocity_noise_mps: 0.3
  dropout: 0.05
  latency_steps: 0
expert:
  budget: {horizon_s: 8, step_s: 0.25, depth: 3}
dagger:                             # a smaller budget than the default: SUMO episodes are slower than highway-env's
  demo_episodes: 20
  episodes_per_round: 10
  rounds: 3
  eval_episodes: 30
seeds:
  train: {start: 0, count: 10000}
  eval: {start: 100000, count: 1000}
  validation: {start: 200000, count: 1000}   # tuning (select, thresholds): never train or eval
