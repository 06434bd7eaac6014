# What a vehicle meets beyond the paper: Latin-hypercube samples of wind, direction,
# gusts, mass and hover-throttle errors, sensor noise level and estimate latency, for
# the observer controllers, in the hover and circle scenarios (noise on, 30 s).
name: robustness
scenarios: [hover, paper-circle]
controllers: [sta-observer, pid-observer]
grid:
  noise: true
  duration_s: 30.0
sample:
  method: lhs
  count: 64
  seed: 13
  dimensions:
    wind_n: [0, 8]                    # N
    wind_direction_deg: [0, 360]      # deg
    ramp_rate_n_s: [0.5, 10]          # N/s
    gust_n: [0, 3]                    # N, 1-cos gust from t = 10 s over gust_duration_s
    gust_duration_s: [0.5, 4]         # s
    mass_error: [-0.1, 0.1]           # true / preset mass - 1
    hover_throttle_error: [-0.15, 0.15]
    noise_scale: [0.5, 3]             # x the measured EKF error model
    latency_s: [0, 0.06]              # s added to the estimate's delays
    seed: {integers: [1, 100000]}
