# The paper's scenarios for every controller over 0-10 N of wind, from all directions:
# paper-circle (force ramped in over 2 s from t = 5 s) and paper-line (air velocity with
# Dryden turbulence, sensor noise on), 11 forces x 8 directions, 880 runs (about 37,000
# simulated seconds).
#
#     stwind-companion campaign config/campaigns/paper.yaml --out paper-out
#     stwind-companion campaign report paper-out
name: paper
scenarios: [paper-circle, paper-line]
controllers: [sta-observer, sta, adaptive-sta, pid, pid-observer]
grid:
  wind_n: {from: 0, to: 10, steps: 11}                 # N
  wind_direction_deg: {from: 0, to: 315, steps: 8}     # deg clockwise from north, where the force points
