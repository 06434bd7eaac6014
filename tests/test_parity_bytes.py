"""Bytes from a broken link: megabytes of noise, then the vehicle must still answer.

A radio that loses sync or a serial line plugged in mid-stream delivers noise; the
MAVLink parser has to find the next frame and the vehicle has to answer a ground
station at once afterwards. ArduCopter does (the real SITL, over TCP on SERIAL1); the
fake must too, and must not queue what it cannot use without bound.

Vehicle time is read from ATTITUDE streamed at 20 Hz on the flooded link itself.
"""

from __future__ import annotations

import random
import socket

import pytest
from pacing import paced
from sitl_client import Client, fast_config, mavlink

from sitl.server import FakeAutopilot, links

NOISE_BYTES = 3 * 2**20
NOISE_SEED = 20260614
ANSWER_WITHIN_S = 1.0
"""Vehicle seconds from the first request after the noise to its answer."""
RETRY_S = 0.2
"""A ground station repeats an unanswered request: a noise frame cut off by the end of
the noise can swallow the first one (ArduPilot's parser skips a bad frame's bytes)."""
CLOCK_HZ = 20.0


def _noise() -> bytes:
    return random.Random(NOISE_SEED).randbytes(NOISE_BYTES)


def write_raw(client: Client, data: bytes) -> None:
    """All of ``data`` on the client's TCP stream (blocks while the vehicle's side is full)."""
    sock: socket.socket = client.conn.port
    sock.setblocking(True)
    try:
        sock.sendall(data)
    finally:
        sock.setblocking(False)


class FloodedLink:
    """A ground station on ``url`` that can also write raw bytes on the same stream."""

    def __init__(self, url: str):
        self.client = Client(url)
        assert self.client.recv("HEARTBEAT", 30.0) is not None
        assert self.client.set_rate(mavlink.MAVLINK_MSG_ID_ATTITUDE, CLOCK_HZ) == mavlink.MAV_RESULT_ACCEPTED
        assert self.client.recv("ATTITUDE", 5.0) is not None

    def now_s(self) -> float:
        """Newest vehicle time after reading everything queued."""
        while (msg := self.client.conn.recv_match(blocking=False)) is not None:
            self.client.last[msg.get_type()] = msg
        return self.client.last["ATTITUDE"].time_boot_ms / 1000.0

    def write_raw(self, data: bytes) -> None:
        write_raw(self.client, data)

    def ask(self, send, reply_type: str, condition, timeout_s: float = 5.0) -> float:
        """Vehicle seconds from the first ``send()`` to the reply (repeated every RETRY_S)."""
        c = self.client
        start = self.now_s()
        while True:
            send()
            sent = c.last["ATTITUDE"].time_boot_ms / 1000.0
            while True:
                msg = c.recv([reply_type, "ATTITUDE"], 5.0)
                assert msg is not None, f"the link went quiet waiting for {reply_type}"
                now = c.last["ATTITUDE"].time_boot_ms / 1000.0
                if msg.get_type() == reply_type and condition(msg):
                    return now - start
                if now - start > timeout_s:
                    raise AssertionError(f"no {reply_type} within {timeout_s} s of vehicle time")
                if now - sent >= RETRY_S:
                    break

    def close(self) -> None:
        self.client.close()


def _flood_and_ask(link: FloodedLink) -> dict:
    c = link.client
    before = link.now_s()
    link.write_raw(_noise())
    flood_s = link.now_s() - before
    param_s = link.ask(
        lambda: c.mav.param_request_read_send(1, 1, b"GUID_TIMEOUT", -1),
        "PARAM_VALUE",
        lambda m: m.param_id == "GUID_TIMEOUT",
    )
    command_s = link.ask(
        lambda: c.mav.command_long_send(
            1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0
        ),
        "COMMAND_ACK",
        lambda m: m.command == mavlink.MAV_CMD_REQUEST_MESSAGE and m.result == mavlink.MAV_RESULT_ACCEPTED,
    )
    return {"flood_s": flood_s, "param_s": param_s, "command_s": command_s}


@pytest.fixture(params=["fake", pytest.param("real", marks=pytest.mark.real_sitl)])
def vehicle_url(request):
    """The URL of a ground-station TCP link on the fake or the real firmware (SERIAL1)."""
    if request.param == "real":
        sitl = request.getfixturevalue("real_sitl")({})
        clock = Client(sitl.url(0))  # SERIAL0: starts the vehicle clock
        assert clock.recv("HEARTBEAT", 30.0) is not None
        yield sitl.url(1), None
        clock.close()
        return
    with FakeAutopilot(fast_config(), ["tcpin:127.0.0.1:0"], speedup=paced(5.0)) as fa:
        yield f"tcp:127.0.0.1:{fa.port}", fa
        assert fa.error is None


def test_noise_then_param_read_and_command_answered(vehicle_url):
    url, fa = vehicle_url
    link = FloodedLink(url)
    try:
        result = _flood_and_ask(link)
    finally:
        link.close()
    assert result["param_s"] < ANSWER_WITHIN_S, result
    assert result["command_s"] < ANSWER_WITHIN_S, result
    if fa is not None:
        stats = fa.links[0].stats
        assert stats.bad_data > 1000  # the noise was parsed, and rejected
        assert stats.per_type["PARAM_REQUEST_READ"] >= 1 and stats.per_type["COMMAND_LONG"] >= 2


def test_fake_receive_buffer_is_bounded_and_drops_the_oldest():
    """A flood slower to drain than it arrives (1 s link latency): the receive buffer
    stays within RX_BUFFER_BYTES, the oldest bytes go (counted), and the newest request,
    behind the flood, is still answered once its latency is over."""
    peak = []
    with FakeAutopilot(
        fast_config(),
        ["tcpin:127.0.0.1:0"],
        speedup=paced(5.0),
        on_step=lambda s: peak.append(s.links[0].buffered_in_bytes),
    ) as fa:
        client = Client(f"tcp:127.0.0.1:{fa.port}")
        assert client.recv("HEARTBEAT", 10.0) is not None
        fa.call(lambda: setattr(fa.faults, "latency_s", 1.0))
        heartbeat = client.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(
            client.mav
        )
        flood = heartbeat * (NOISE_BYTES // len(heartbeat))
        write_raw(client, flood)
        asked = fa.firmware.time_boot_s
        client.mav.param_request_read_send(1, 1, b"GUID_TIMEOUT", -1)
        reply = client.recv("PARAM_VALUE", 20.0, lambda m: m.param_id == "GUID_TIMEOUT")
        answered = fa.firmware.time_boot_s
        client.close()
        assert fa.error is None
    stats = fa.links[0].stats
    assert reply is not None and 2.0 <= answered - asked < 3.5  # 1 s in, 1 s out, plus the flood
    assert max(peak) <= links.RX_BUFFER_BYTES
    assert stats.overflow_in > len(flood) // 2
    assert stats.per_type["HEARTBEAT"] < len(flood) // len(heartbeat) // 2  # most never reached the parser
