# /etc/stwind-companion/config.yaml: the drone's overrides of config/default.yaml
# (every key there is commented with its unit and source; set only what differs).
# Install: sudo install -D -m 640 -g stwind systemd/config.yaml /etc/stwind-companion/config.yaml
# Then: stwind-companion check --config /etc/stwind-companion/config.yaml

mavlink:
  # ArduCopter's telemetry output in /etc/default/arducopter: -A udp:127.0.0.1:14550.
  # The unit passes --connect ${STWIND_CONNECT} (same default); `check` uses this one.
  connect: "udpin:127.0.0.1:14550"
  # MAVLink 2 signing: the 32-byte key given to the autopilot (SETUP_SIGNING), in a file
  # owned by stwind with mode 600 (a key readable by others is refused):
  # signing_key_file: /etc/stwind-companion/signing.key
  # false: refuse to fly while GUID_OPTIONS lacks bit 3 (set GUID_OPTIONS = 8 once);
  # true: the companion sets it on connect.
  set_guid_options: false

supervisor:
  engage: on_guided                 # the pilot arms and flies; GUIDED in the air hands over

logging:
  log_dir: /var/log/stwind-companion  # the unit's LogsDirectory=, writable by the service

# Your vehicle, not the paper's 1.05 kg quadrotor: its take-off mass is the one figure to
# write (README "Your vehicle"). The thrust limits follow from it, the wind-alarm levels
# from it and the ANGLE_MAX the autopilot reports (docs/method.md#wind-alarm).
# vehicle:
#   mass_kg: 1.8

service:
  exit_mode: LAND                   # on systemctl stop while flying: LAND | BRAKE | LOITER
  on_restart_in_flight: LAND        # restarted while flying in GUIDED: LAND | BRAKE | LOITER
