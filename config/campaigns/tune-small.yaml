# The scoring campaign of `stwind-companion tune` (its default): the circle for 25 s
# (steady window 15-25 s) in 16 Latin-hypercube samples of wind, direction, mass and
# hover-throttle errors. Winds are newtons: for a heavier vehicle than the paper's
# 1.05 kg, pass a campaign with winds scaled to its capacity (--campaign).
name: tune-small
scenarios: [paper-circle]
controllers: [sta-observer]
grid:
  duration_s: 25.0
sample:
  method: lhs
  count: 16
  seed: 5
  dimensions:
    wind_n: [0, 6]                    # N
    wind_direction_deg: [0, 360]      # deg
    mass_error: [-0.1, 0.1]
    hover_throttle_error: [-0.1, 0.1]
