# The thesis pool of scenarios/thesis/pool_light_round_robin.yaml (Figs. 12-14) with the
# round robin replaced by decentralized TDMA (one 7 s slot per vehicle from a shared clock, in the manner of Goby's MAC).
# Everything else is identical, so a run j of each is directly comparable (same starts, same errors),
# except that these select the improved rules (mission.recovery); the thesis pool keeps the
# thesis's rules (add missionsim.mission.recovery.IMPROVED_RULES to compare like with like).
# Measured convergence (SINR reception, runs 0-99, converged with its 95 % Wilson interval;
#   docs/mission.md, Convergence rates, rows 12, 13, 33); each line is a row, reproduced by
#   python benchmarks/convergence_rates.py --out DIR --runs 100 --scenarios protocols/pool_tdma.yaml FLAGS
#   - --losses 0.2 (main c2c5cdb): 100 / 100 (0.963-1.000), median 287 s, no run pinned
#   - thesis's rules, --losses 0.2 --baseline (main a6e7ad5): 77 / 100 (0.678-0.842), median
#     553 s, 23 runs pinned (22 blocked); failed: 23 runs, listed in row 13 (stale fit 14,
#     walking away 9)
#   - --losses 0 (main c2c5cdb): 100 / 100 (0.963-1.000), median 231 s, no run pinned
name: pool-tdma
description: the thesis pool (Figs. 12-14) with the tdma protocol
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
  recovery: {progress_cycles: 15, boundary_steps: 8, subspace_fit: true, indefinite_fit: best_reading, stale_s: 280.0,
             probe_remeasure: true}   # docs/mission.md
  cycle: {positioning_s: 2.0, sampling_s: 5.0, sample_hz: 5.0}
  exhaustive: {spacing_m: 2.5, speed_mps: 1.0, lane_axis: x}
  comms:
    channel: {bitrate_bps: 80.0, max_range_m: 2000.0}
    protocol: {kind: tdma, slot_s: 7.0, guard_s: 0.5}
