# paper-circle for every controller, 0-10 N from 8 directions: 200 runs of 40 s, the
# campaign whose wall time docs/architecture.md#campaigns gives.
name: paper-circle-200
scenarios: [paper-circle]
controllers: [sta-observer, sta, adaptive-sta, pid, pid-observer]
grid:
  wind_n: {from: 0, to: 10, steps: 5}                  # N: 0, 2.5, 5, 7.5, 10
  wind_direction_deg: {from: 0, to: 315, steps: 8}     # deg
