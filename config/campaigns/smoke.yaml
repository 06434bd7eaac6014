# A quick look (about a minute on 2 cores): two controllers in the hover scenario, 12 s,
# four wind forces from two directions, with and without a 1-cos gust.
#
#     stwind-companion campaign config/campaigns/smoke.yaml --out smoke-out
#     stwind-companion campaign report smoke-out
name: smoke
scenarios: [hover]
controllers: [sta-observer, pid]
grid:
  duration_s: 12.0
  wind_n: {from: 0, to: 6, steps: 4}          # N
  wind_direction_deg: [0, 90]                 # deg, where the force points (90: east)
  gust_n: [0, 2]                              # N, 1-cos gust peak at t = 8 s over 2 s
  gust_start_s: 8.0
