# SUMO: a dense 4-lane highway (about 100 vehicles), built from plain XML under scenarios/sumo/.
name: sumo-highway
description: SUMO - dense 4-lane highway, about 100 IDM/LC2013 vehicles, 40 s
backend: sumo
sumo:
  network: sumo/highway.nod.xml     # plain nodes + edges: built with netconvert once, cached
  edges: sumo/highway.edg.xml
  routes: [sumo/highway.rou.xml]    # vTypes and flows (the demand)
  step_length_s: 0.1                # SUMO step [s]
  seed: 0                           # mixed with the episode seed into SUMO's --seed
  duration_s: 40                    # after the ego enters [s]
  decision_hz: 1
  collision_action: warn
  ego:
    route: [AB, BC]
    vtype: ego
    depart_time_s: 110              # warm-up: the road is full when the ego enters
    depart_pos: "300"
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
  instant_lane_changes: true        # SUMO's cars jump lanes in one step into a lane the ego straddles
                                    # (validation 200000-200099: 0/100 collisions; 200000-200029 without it: 2/30)
dagger:                             # a smaller budget than the default: SUMO episodes are slower than highway-env's
  demo_episodes: 20
  episodes_per_round: 10
  rounds: 3
  eval_episodes: 30
seeds:
  train: {start: 0, count: 10000}
  eval: {start: 100000, count: 1000}
  validation: {start: 200000, count: 1000}   # tuning (select, thresholds): never train or eval
