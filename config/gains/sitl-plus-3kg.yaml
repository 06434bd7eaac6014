# Gains for ArduPilot SITL's 3 kg "+" frame, tuned by
#     stwind-companion tune --vehicle sitl-plus-3kg --config companion-3kg.yaml \
#         --campaign config/campaigns/tune-sitl-3kg.yaml --trials 32 --out tune-3kg
# (companion-3kg.yaml: `vehicle: {mass_kg: 3.0}`; 12 sampled winds and errors per trial,
# TPE, seed 0): score 0.0009 m against 0.0041 m for the defaults (p95 steady RMSE plus
# penalties, in-process simulator). A complete companion config: `--config` this file.
# On the real firmware: tests/test_real_sitl_flight.py::test_tuned_gains_fly_the_real_firmware.
vehicle:
  mass_kg: 3.0
controller:
  horizontal:
    kp: 3.029469551837959
    k1: 2.7921404734770467
    k2: 0.8792596531211445
    sat_eps_m_s: 0.036355345161017794
  altitude:
    lambda_z: 1.1673539884750117
    k1: 2.4691059714322905
    k2: 1.5384494155392592
    sat_eps_m_s: 0.30544496165484286
  observer:
    gains_x:
    - 7.804971166948359
    - 6.29457382583592
    - 19.370589161683792
    gains_y:
    - 7.804971166948359
    - 6.29457382583592
    - 19.370589161683792
