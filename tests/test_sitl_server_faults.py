"""The fake ArduCopter against a hostile or broken link: signing, random bytes and
nonsense messages, injected faults (drop, cut, latency, corruption), an unhealthy EKF.
Times are SIM times from time_boot_ms.
"""

from __future__ import annotations

import math
import random
import time

from sitl_client import Client, fast_config, mavlink

from sitl.server import FakeAutopilot

HEALTHY_GPS_FLAGS = 831  # 1|2|4|8|16|32|256|512 (autotest wait_ekf_happy)


def _sim_s(msg) -> float:
    return msg.time_boot_ms / 1000.0


def test_signing_drops_unsigned_setpoints_and_flies_signed():
    key = bytes(range(32))
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=10.0, airborne=True, signing_key=key) as fa:
        unsigned = Client(fa.port)
        hb = unsigned.recv("HEARTBEAT", 3.0)
        assert hb is not None and hb._header.incompat_flags & mavlink.MAVLINK_IFLAG_SIGNED  # telemetry is signed
        q_nose_down = (math.cos(math.radians(-7.5)), 0.0, math.sin(math.radians(-7.5)), 0.0)  # pitch -15 deg
        t0 = fa.firmware.time_boot_s
        while fa.firmware.time_boot_s < t0 + 1.5:
            unsigned.attitude(q_nose_down, 0.5)
            time.sleep(0.004)
        assert abs(fa.plant.truth.velocity_ned[0]) < 0.05 and abs(fa.plant.truth.pitch) < math.radians(1.0)
        assert unsigned.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 9, timeout_s=0.5) is None  # unsigned command ignored
        signed = Client(fa.port, key=key)
        t0 = fa.firmware.time_boot_s
        while fa.firmware.time_boot_s < t0 + 1.5:
            signed.attitude(q_nose_down, 0.5)
            time.sleep(0.004)
        assert fa.plant.truth.velocity_ned[0] > 1.0 and fa.plant.truth.pitch < math.radians(-10.0)
        assert signed.set_mode(5) == mavlink.MAV_RESULT_ACCEPTED
        unsigned.close()
        signed.close()


def test_setup_signing_message_turns_signing_on_but_not_while_armed():
    key = bytes(range(100, 132))
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=20.0, airborne=True) as fa:
        c = Client(fa.port)
        c.mav.setup_signing_send(1, 1, list(key), 1000)
        assert c.set_mode(5) == mavlink.MAV_RESULT_ACCEPTED  # armed: SETUP_SIGNING ignored (PR #10311)
        assert not fa.links[0].signing_enabled
        assert c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196) == mavlink.MAV_RESULT_ACCEPTED  # forced disarm
        c.mav.setup_signing_send(1, 1, list(key), 1000)
        assert c.set_mode(4, timeout_s=0.5) is None  # now unsigned commands are dropped, no ACK
        assert fa.links[0].signing_enabled
        signed = Client(fa.port, key=key)
        assert signed.set_mode(4) == mavlink.MAV_RESULT_ACCEPTED
        signed.mav.setup_signing_send(1, 1, [0] * 32, 0)  # all-zero key: signing off
        assert c.set_mode(5) == mavlink.MAV_RESULT_ACCEPTED
        c.close()
        signed.close()


def _random_message(rng: random.Random, mav):
    """A valid MAVLink 2 message of a random type with random field values."""
    names = [n for n in dir(mavlink) if n.startswith("MAVLink_") and n.endswith("_message")]
    while True:
        cls = getattr(mavlink, rng.choice(names))
        if cls is mavlink.MAVLink_setup_signing_message or not hasattr(cls, "fieldnames") or not cls.fieldnames:
            continue  # a random signing key would (rightly) lock the test client out
        args = []
        for name, ftype, length in zip(cls.fieldnames, cls.fieldtypes, cls.array_lengths or [0] * len(cls.fieldnames)):

            def one():
                if ftype == "char":
                    return bytes(rng.randrange(32, 127) for _ in range(max(1, length)))
                if ftype in ("float", "double"):
                    return rng.choice([0.0, 1.0, -1.0, 1e9, float("nan"), float("inf"), rng.uniform(-1e4, 1e4)])
                bits = {
                    "int8_t": 7,
                    "uint8_t": 8,
                    "int16_t": 15,
                    "uint16_t": 16,
                    "int32_t": 31,
                    "uint32_t": 32,
                    "int64_t": 63,
                    "uint64_t": 64,
                }[ftype.replace("_mavlink_version", "")]
                lo = -(2**bits) if ftype.startswith("int") else 0
                return rng.randrange(lo, 2**bits)

            if name in ("target_system",):
                args.append(rng.choice([0, 1, 1, 7]))
            elif ftype == "char":
                args.append(one())
            elif length:
                args.append([one() for _ in range(length)])
            else:
                args.append(one())
        try:
            return cls(*args)
        except (TypeError, ValueError, OverflowError):
            continue


def test_fuzz_random_bytes_and_nonsense_messages_never_stop_it():
    rng = random.Random(5)
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=20.0, airborne=True) as fa:
        c = Client(fa.port)
        sent = bad_packs = 0
        for _ in range(1000):  # a fixed amount, not a wall-clock window: the same on a busy machine
            if rng.random() < 0.4:
                c.conn.write(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))))
            else:
                msg = _random_message(rng, c.mav)
                try:
                    c.mav.send(msg)
                except Exception:  # noqa: BLE001 - some random values do not pack; that is the client's problem
                    bad_packs += 1
            sent += 1
            if sent % 50 == 0:
                time.sleep(0.002)  # lets the fake's loop read (UDP would drop a burst)
        assert fa.running and fa.error is None
        stats = fa.stats()
        assert stats["bad_data"] > 100 and stats["received"] > 100
        # Still answering: restore the default heartbeat rate (a nonsense message may
        # have stopped it, as it would on ArduCopter), read a parameter, see a heartbeat.
        # Stop every stream the nonsense may have started (a flood would overflow the
        # client's UDP buffer), fire and forget, as a ground station cleaning up would.
        for msg_id in fa.telemetry.builders:
            c.mav.command_long_send(
                1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, -1 if msg_id else 0, 0, 0, 0, 0, 0
            )
        drain_end = time.monotonic() + 1.0
        while time.monotonic() < drain_end and c.recv(timeout_s=0.05) is not None:
            pass
        # A flood can overflow the client's UDP buffer and lose an ACK: retry as a GCS would.
        results = [c.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 0, timeout_s=2.0) for _ in range(3)]
        assert mavlink.MAV_RESULT_ACCEPTED in results
        assert c.recv("HEARTBEAT", 3.0) is not None
        c.mav.param_request_read_send(1, 1, b"GUID_TIMEOUT", -1)
        assert c.recv("PARAM_VALUE", 2.0, lambda m: m.param_id == "GUID_TIMEOUT") is not None
        truth = fa.plant.truth
        assert all(math.isfinite(v) for v in (*truth.position_ned, *truth.velocity_ned))
        c.close()


def test_fault_injection_drop_cut_latency_corrupt():
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=20.0) as fa:
        c = Client(fa.port)
        assert c.set_rate(mavlink.MAVLINK_MSG_ID_ATTITUDE, 50) == mavlink.MAV_RESULT_ACCEPTED
        t_set = fa.call(lambda: (setattr(fa.faults, "drop_out_fraction", 0.5), fa.firmware.time_boot_s)[1])
        first = c.recv("ATTITUDE", 2.0, lambda m: _sim_s(m) > t_set)
        n, last = 0, first
        while _sim_s(last) - _sim_s(first) < 4.0:
            last = c.recv("ATTITUDE", 2.0)
            n += 1
        assert 0.35 < n / 200.0 < 0.65  # half of 50 Hz x 4 s lost
        fa.call(lambda: setattr(fa.faults, "drop_out_fraction", 0.0))
        # A 2 s cut: no ATTITUDE stamped inside the window arrives.
        start = fa.call(lambda: (fa.faults.cut_link(fa.firmware.time_boot_s + 0.5, 2.0), fa.faults.cut_start_s)[1])
        stamps = []
        while not stamps or stamps[-1] < start + 3.0:
            stamps.append(_sim_s(c.recv("ATTITUDE", 2.0)))
        assert not [t for t in stamps if start + 0.005 < t < start + 1.995]  # stamps are rounded to 1 ms
        assert [t for t in stamps if t >= start + 2.0]
        # Latency 0.5 s of sim time each way: an ACK takes at least 1 s of sim time.
        fa.call(lambda: setattr(fa.faults, "latency_s", 0.5))
        t0 = fa.firmware.time_boot_s
        assert c.set_mode(4) == mavlink.MAV_RESULT_ACCEPTED
        assert fa.firmware.time_boot_s - t0 >= 1.0 - 1e-6
        fa.call(lambda: setattr(fa.faults, "latency_s", 0.0))
        # Corrupted bytes: the client's CRC check rejects some, the rest decode.
        fa.call(lambda: setattr(fa.faults, "corrupt_out_fraction", 0.5))
        good = [c.recv("ATTITUDE", 2.0) for _ in range(50)]
        assert all(m is not None for m in good)
        assert c.conn.mav.total_receive_errors > 10
        c.close()


def test_ekf_unhealthy_spell_triggers_failsafe_land_and_gps_glitch_flag():
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=20.0, airborne=True) as fa:
        c = Client(fa.port)
        c.set_rate(mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT, 10)
        c.set_rate(mavlink.MAVLINK_MSG_ID_ATTITUDE, 20)  # timestamps for c.last_time_boot_s
        fa.call(lambda: fa.firmware.inject_gps_glitch(1.0, (3.0, 0.0, 0.0)))
        report = c.recv("EKF_STATUS_REPORT", 2.0, lambda m: m.flags & mavlink.EKF_GPS_GLITCHING)
        assert report is not None
        assert c.recv("EKF_STATUS_REPORT", 3.0, lambda m: not m.flags & mavlink.EKF_GPS_GLITCHING) is not None
        t0 = fa.call(lambda: (fa.firmware.inject_ekf_unhealthy(5.0), fa.firmware.time_boot_s)[1])
        bad = c.recv("EKF_STATUS_REPORT", 2.0, lambda m: not m.flags & mavlink.EKF_POS_HORIZ_ABS)
        assert bad is not None and bad.velocity_variance > fa.firmware.params.ekf_threshold
        assert c.recv("STATUSTEXT", 5.0, lambda m: m.text == "EKF Failsafe: changed to LAND Mode") is not None
        hb = c.wait_heartbeat(lambda m: m.custom_mode == 9)
        assert hb is not None and hb.system_status == mavlink.MAV_STATE_CRITICAL
        assert 1.0 <= c.last_time_boot_s - t0 < 2.2  # failsafe after 1 s, seen at the next 1 Hz heartbeat
        c.close()
