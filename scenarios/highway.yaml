# The quick default world: a 3-lane highway with about 20 vehicles for 30 s.
# Copy this file and change any value; `drive-il scenarios check FILE` tells you what is wrong.
name: highway
description: Quick default - 3-lane highway, 20 vehicles, 30 s, 1 decision per second
backend: highway
road:
  env_id: highway-fast-v0   # any single-ego highway-env id
  lanes: 3
  vehicles: 20              # other vehicles
  density: 1.0              # traffic density factor (higher = closer spacing)
  duration_s: 30            # episode length [s]
  simulation_hz: 5          # physics steps per second [Hz]
  decision_hz: 1            # policy decisions per second [Hz]
action:
  space: discrete_meta      # discrete_meta | continuous
  target_speeds_mps: [15, 20, 25, 30]   # 15: the ego can follow a leader slower than 20 m/s instead of being boxed in behind it (README, status)
sensor:                     # what the student sees; the expert always sees the privileged world
  type: kinematics          # kinematics | lidar | occupancy_grid
  vehicles: 5               # K nearest vehicles reported
  range_m: 60               # detection range [m]
  position_noise_m: 0.5     # Gaussian sigma [m]
  velocity_noise_mps: 0.3   # Gaussian sigma [m/s]
  dropout: 0.05             # probability a vehicle is missed in a step
  latency_steps: 0          # decision steps of delay
expert:                     # the privileged planner (sees every vehicle and its intentions)
  budget:                   # compute budget: the cost/quality knob (benchmarks/expert_budget.py)
    horizon_s: 8            # look-ahead [s]
    step_s: 0.25            # prediction resolution [s]
    depth: 3                # meta-actions planned ahead: 5**depth candidates
  decision_margin: 0.1      # keep IDLE unless another action is this much cheaper: decisive, imitable labels
seeds:                      # disjoint: training never sees an evaluation world
  train: {start: 0, count: 10000}
  eval: {start: 100800, count: 600}   # 100000-100799 spent by earlier final measurements; 100800-100999: the s23 draw, the next starts at 101000
  validation: {start: 200000, count: 1000}   # tuning (select, thresholds): never train or eval
dagger:                     # the main job's budget (drive-il run); BC gets the same label counts
  demo_episodes: 40         # round 0: expert demonstrations
  rounds: 6
  episodes_per_round: 80    # the student drives, the expert labels every state and takes over when unsafe
  eval_episodes: 50         # every policy in the report (the autopilot, each BC budget, each DAgger round)
  final_eval_episodes: 200  # the expert and the final BC and DAgger students: what the findings rest on
student:
  final_ensemble: 5         # the final BC and DAgger students: 5 networks each (README, status: ensembles on one run's labels)
  ensemble_veto: max        # an ensemble vetoes an action when any member's collision probability is above the threshold
  final_safety_threshold: 0.4        # the final students' veto of IDLE, FASTER and SLOWER (round students: 0.05)
  final_lane_change_threshold: 0.05  # and of lane changes (README, status: the veto chosen on validation seeds)
