# SUMO: a 2-lane highway with an on-ramp (lane drop after 250 m), built from plain XML.
name: sumo-merge
description: SUMO - on-ramp merge on a 2-lane highway, 30 s
backend: sumo
sumo:
  network: sumo/merge.nod.xml
  edges: sumo/merge.edg.xml
  connections: sumo/merge.con.xml
  routes: [sumo/merge.rou.xml]
  step_length_s: 0.1
  seed: 0
  duration_s: 30
  decision_hz: 1
  collision_action: warn
  ego:
    route: [AB, BC, CD]
    vtype: ego
    depart_time_s: 80
    depart_pos: "250"
    depart_lane: free
    depart_speed: desired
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
