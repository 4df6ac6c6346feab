# Chapter III (Figs. 12-14): the pool trial as a mission. Ten vehicles start in a row at one
# edge of the 50 x 50 x 8 m pool and swim the exhaustive lawnmower (III.D, Fig. 10), lanes
# 5 m apart along x, each at its own depth. The light at (0, 0, -6) is seen only within
# about 8 m (threshold 1/8^2), so only the vehicles whose lanes pass near it detect
# (Fig. 13); they switch to the cooperative search once their Optdata allows a well-posed
# fit, and broadcast their best 4 readings when their round-robin turn comes (every 7N s,
# III.E); the others switch on received readings and follow (Fig. 14) until every vehicle
# is within 5 m of the light.
# The file keeps the thesis's rules. With the improved rules selected (mission.recovery's
#   IMPROVED_RULES, as the benchmark does), SINR reception and 20 % loss, runs 0-99 (main
#   c2c5cdb, the present improved rules; rates row 10): 100 / 100 converged (95 % Wilson
#   0.963-1.000), median 287 s, no run pinned:
#   python benchmarks/convergence_rates.py --out DIR --runs 100 --scenarios thesis/pool_light_round_robin.yaml --losses 0.2
#   Under the file's own (the thesis's) rules, the same runs (the --baseline twin): 83 / 100
#   (0.745-0.891), median 539 s; the 17 failures are 12 stale fits and 5 walks away (row 11):
#   python benchmarks/convergence_rates.py --out DIR --runs 100 --scenarios thesis/pool_light_round_robin.yaml --losses 0.2 --baseline
name: thesis-pool-light-round-robin
description: Savage (2003) III.E, Figs. 12-14 -- exhaustive search, detection, round robin, convergence
seed: 2003
model: mission
dims: 3
team:
  size: 10
  start:
    kind: explicit
    positions_m:
      - [-24.0, -23.75, -2.0]
      - [-24.0, -21.25, -7.0]
      - [-24.0, -18.75, -3.0]
      - [-24.0, -16.25, -6.0]
      - [-24.0, -13.75, -4.0]
      - [-24.0, -11.25, -5.0]
      - [-24.0, -8.75, -5.0]
      - [-24.0, -6.25, -4.0]
      - [-24.0, -3.75, -6.0]
      - [-24.0, -1.25, -3.0]
source:
  kind: light
  position_m: [0.0, 0.0, -6.0]
  power: 1.0
  threshold: 0.015625       # 1 / 8^2: a reading is positive within 8 m of the light
  objective: inverse
search:
  method: thesis
  max_step_m: 1.0
errors:
  sensor_noise_pct: 1.0
  position_m: 0.1
  position_axes: xyz      # the fix errs in depth too, as in the runs docs/ quote (default: xy)
  heading_deg: 2.0
stop:
  radius_m: 5.0
  max_updates: 500
  max_time_s: 3600.0
mission:
  cycle: {positioning_s: 2.0, sampling_s: 5.0, sample_hz: 5.0}
  exhaustive: {spacing_m: 2.5, speed_mps: 1.0, lane_axis: x}
  comms:
    channel: {bitrate_bps: 80.0, max_range_m: 2000.0}
    protocol: {kind: round_robin}
