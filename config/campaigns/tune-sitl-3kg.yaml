# tune's scoring campaign for ArduPilot SITL's 3 kg "+" frame: winds scaled to its LAND
# capacity (m g tan(ANGLE_MAX 30 deg) = 17 N), otherwise as tune-small.yaml.
#
#     printf 'vehicle: {mass_kg: 3.0}\n' > companion-3kg.yaml
#     stwind-companion tune --vehicle sitl-plus-3kg --config companion-3kg.yaml \
#         --campaign config/campaigns/tune-sitl-3kg.yaml --out tune-3kg
name: tune-sitl-3kg
scenarios: [paper-circle]
controllers: [sta-observer]
grid:
  duration_s: 25.0
sample:
  method: lhs
  count: 12
  seed: 5
  dimensions:
    wind_n: [0, 14]                   # N
    wind_direction_deg: [0, 360]      # deg
    mass_error: [-0.08, 0.08]
    hover_throttle_error: [-0.08, 0.08]
