-- stwind-companion watchdog, an ArduCopter Lua script (docs/arducopter.md#companion-watchdog).
--
-- ArduCopter flies the last SET_ATTITUDE_TARGET for GUID_TIMEOUT after the companion goes
-- quiet, then levels with zero climb rate and drifts with the wind and its own speed
-- (ModeGuided::angle_control_run in ArduCopter/mode_guided.cpp). This script brakes
-- instead: armed in GUIDED, once the companion's setpoints have started, STW_WD_TMO
-- seconds without one switch the vehicle to mode STW_WD_MODE (17, BRAKE: stop and hold
-- the position). Install: copy to APM/scripts/ on the autopilot and set SCR_ENABLE 1.

local PARAM_TABLE_KEY = 83
assert(param:add_table(PARAM_TABLE_KEY, "STW_", 2), "could not add the STW_ parameter table")
assert(param:add_param(PARAM_TABLE_KEY, 1, "WD_TMO", 0.3), "could not add STW_WD_TMO")
assert(param:add_param(PARAM_TABLE_KEY, 2, "WD_MODE", 17), "could not add STW_WD_MODE")

local SET_ATTITUDE_TARGET = 82
local MODE_GUIDED = 4
local PERIOD_MS = 10

mavlink:init(8, 1)
mavlink:register_rx_msgid(SET_ATTITUDE_TARGET)

local last_setpoint_ms = nil -- newest SET_ATTITUDE_TARGET while armed in GUIDED

local function update()
  local now_ms = millis():tofloat()
  while mavlink:receive_chan() do
    last_setpoint_ms = now_ms
  end
  if not arming:is_armed() or vehicle:get_mode() ~= MODE_GUIDED then
    last_setpoint_ms = nil
  elseif last_setpoint_ms and now_ms - last_setpoint_ms > 1000 * param:get("STW_WD_TMO") then
    local mode = math.floor(param:get("STW_WD_MODE"))
    local quiet_s = (now_ms - last_setpoint_ms) / 1000
    last_setpoint_ms = nil
    if vehicle:set_mode(mode) then
      gcs:send_text(4, string.format("STW watchdog: no setpoint for %.2f s, mode %d", quiet_s, mode))
    else
      gcs:send_text(3, string.format("STW watchdog: no setpoint for %.2f s, mode %d refused", quiet_s, mode))
    end
  end
  return update, PERIOD_MS
end

gcs:send_text(6, "STW watchdog running")
return update()
