# SUMO: a 3-lane highway with a one-lane on-ramp into a 4-lane acceleration section (back to 3 after 300 m); the ego starts ON THE RAMP.
name: sumo-onramp
description: SUMO - the ego merges from an on-ramp onto a 3-lane highway (cars and trucks), 40 s
backend: sumo
sumo:
  network: sumo/onramp.nod.xml
  edges: sumo/onramp.edg.xml
  connections: sumo/onramp.con.xml
  routes: [sumo/onramp.rou.xml]
  step_length_s: 0.1
  seed: 0
  duration_s: 40
  decision_hz: 1
  collision_action: warn
  internal_lanes: true              # vehicles cross B and C on lanes: without them SUMO's cars jump ~10 m ahead
                                    # at C while the ego drives on (validation 200337: a car 7.8 m behind landed beside it)
  ego:
    route: [ramp, BC, CD]
    vtype: ego
    depart_time_s: 80
    depart_pos: "0"
    depart_lane: "0"
    depart_speed: desired
action:
  space: discrete_meta
  target_speeds_mps: [10, 15, 20, 25, 30]   # the ramp (22 m/s) has slow cars and trucks: 20 m/s is too fast to follow them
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
  instant_lane_changes: true        # SUMO's cars jump lanes in one step into a lane the ego straddles (validation 200196)
dagger:                             # a smaller budget than the default: SUMO episodes are slower than highway-env's
  demo_episodes: 20
  episodes_per_round: 10
  rounds: 3
  eval_episodes: 30
seeds:
  train: {start: 0, count: 10000}
  eval: {start: 100000, count: 1000}
  validation: {start: 200000, count: 1000}   # tuning (select, thresholds): never train or eval
