# Lane keeping on a curvy road: the recoverable regime of the horizon bound (the ALVINN setting).
# One car, continuous steering at 10 Hz, a 4 m sine lane, no traffic; a drift costs (offset / width)^2
# per decision (the cost: section) and steering back recovers it. The expert steers by pure pursuit on the exact lane;
# the student sees a noisy lane camera with a 5 m preview.
name: lane-keeping
description: Lane keeping - steer a curvy 4 m lane at 8.3 m/s, 10 decisions per second, no traffic
backend: highway
road:
  env_id: drive-il-lane-keeping-v0   # highway-env's lane-keeping-v0 with a seeded start (drive_il/sim/highway_lane_keeping.py)
  engine: stock             # one car, no traffic: nothing for the fast engine to speed up
  duration_s: 10            # episode length [s]: 100 decisions
  simulation_hz: 10         # physics steps per second [Hz]
  decision_hz: 10           # policy decisions per second [Hz]
action:
  space: continuous
  longitudinal: false       # steering only; highway-env holds the speed
  steering_range_rad: [-0.5, 0.5]
sensor:
  type: lane                # a lane camera: offset, heading error, speed, heading change 5 m ahead
  offset_noise_m: 0.2
  heading_noise_rad: 0.02
  preview_m: [5.0]
  latency_steps: 0
cost:                       # the task cost (drive_il/config_cost.py): here only the drift from the centre line
  collision: 1.0            # nothing to hit; a step costs at most 1 as everywhere
  lane_offset: 1.0          # (offset / lane width)^2 per decision: 1 - highway-env's lane-keeping reward
  progress: 0.0             # highway-env holds the speed: nothing to choose
  headway: 0.0              # no traffic
  comfort: 0.0
  lane_change: 0.0          # one lane
seeds:
  train: {start: 0, count: 10000}
  eval: {start: 100000, count: 1000}
  validation: {start: 200000, count: 1000}   # tuning: never train or eval
dagger:
  demo_episodes: 20
  rounds: 4
  episodes_per_round: 10
  eval_episodes: 50
  final_eval_episodes: 100
