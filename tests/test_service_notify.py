"""sd_notify over a real AF_UNIX datagram socket, path and abstract."""

from __future__ import annotations

import os
import socket
import threading
import time
import uuid

import pytest

from stwind_companion.service.notify import PINGS_PER_WATCHDOG_PERIOD, Notifier


class NotifyListener:
    """The service manager's end: a datagram socket that records (wall time, message)."""

    def __init__(self, address: str | bytes):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(address)
        self.sock.settimeout(0.05)
        self.messages: list[tuple[float, str]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    @classmethod
    def on_path(cls, tmp_path) -> tuple[NotifyListener, str]:
        path = str(tmp_path / "notify.sock")
        return cls(path), path

    @classmethod
    def abstract(cls) -> tuple[NotifyListener, str]:
        name = f"stwind-test-{uuid.uuid4().hex}"
        return cls(b"\0" + name.encode()), "@" + name

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            self.messages.append((time.monotonic(), data.decode()))

    def wait_for(self, prefix: str, timeout_s: float = 20.0) -> str | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for _, m in list(self.messages):
                if m.startswith(prefix):
                    return m
            time.sleep(0.005)
        return None

    def close(self) -> list[tuple[float, str]]:
        time.sleep(0.06)  # datagrams in flight
        self._stop.set()
        self._thread.join(1.0)
        self.sock.close()
        return self.messages

    def non_watchdog(self) -> list[str]:
        return [m for _, m in self.messages if m != "WATCHDOG=1"]

    def pings(self) -> list[float]:
        return [t for t, m in self.messages if m == "WATCHDOG=1"]


@pytest.mark.parametrize("kind", ["path", "abstract"])
def test_messages_arrive_in_order_on_path_and_abstract_sockets(tmp_path, kind):
    listener, address = NotifyListener.on_path(tmp_path) if kind == "path" else NotifyListener.abstract()
    n = Notifier({"NOTIFY_SOCKET": address, "WATCHDOG_USEC": "2000000"})
    assert n.enabled and n.watchdog_enabled and n.watchdog_period_s == pytest.approx(2.0)
    assert n.ready("connected to udpin:127.0.0.1:14550")
    assert n.status("TRACKING: pilot selected GUIDED\nin the air")
    assert n.watchdog()
    assert n.stopping("SIGTERM received")
    messages = [m for _, m in listener.close()]
    assert messages == [
        "READY=1\nSTATUS=connected to udpin:127.0.0.1:14550",
        "STATUS=TRACKING: pilot selected GUIDED in the air",  # one line for systemctl status
        "WATCHDOG=1",
        "STOPPING=1\nSTATUS=SIGTERM received",
    ]
    assert n.sent == 4


def test_without_notify_socket_everything_is_a_no_op(tmp_path):
    n = Notifier({})
    assert not n.enabled and not n.watchdog_enabled
    assert not n.ready("x") and not n.status("y") and not n.watchdog() and not n.stopping()
    assert n.sent == 0


def test_watchdog_pings_at_a_quarter_of_the_period_by_the_wall_clock(tmp_path):
    listener, address = NotifyListener.on_path(tmp_path)
    now = [100.0]
    n = Notifier({"NOTIFY_SOCKET": address, "WATCHDOG_USEC": "1000000"}, clock=lambda: now[0])
    assert n.ping_interval_s == pytest.approx(1.0 / PINGS_PER_WATCHDOG_PERIOD)
    sent_at = []
    while now[0] < 103.0:  # a loop turn every 10 ms for 3 s
        if n.watchdog_if_due():
            sent_at.append(now[0])
        now[0] += 0.01
    listener.close()
    gaps = [b - a for a, b in zip(sent_at, sent_at[1:])]
    assert len(sent_at) == 12 and max(gaps) <= 0.25 + 0.011
    assert len(listener.pings()) == 12


@pytest.mark.parametrize(
    "env, expected",
    [
        ({"WATCHDOG_USEC": "5000000"}, 5.0),
        ({"WATCHDOG_USEC": "5000000", "WATCHDOG_PID": str(os.getpid())}, 5.0),
        ({"WATCHDOG_USEC": "5000000", "WATCHDOG_PID": str(os.getpid() + 1)}, None),  # meant for another process
        ({"WATCHDOG_USEC": "0"}, None),
        ({"WATCHDOG_USEC": "soon"}, None),
        ({}, None),
    ],
)
def test_watchdog_period_from_the_environment(tmp_path, env, expected):
    n = Notifier({"NOTIFY_SOCKET": str(tmp_path / "x.sock"), **env})
    assert n.watchdog_period_s == (pytest.approx(expected) if expected is not None else None)
    assert n.watchdog_enabled is (expected is not None)


def test_unreachable_or_unsupported_socket_turns_notifications_off_without_raising(tmp_path, caplog):
    gone = Notifier({"NOTIFY_SOCKET": str(tmp_path / "nobody-listens.sock"), "WATCHDOG_USEC": "1000000"})
    assert gone.enabled
    assert not gone.ready("x")
    assert not gone.enabled and not gone.watchdog() and gone.sent == 0
    assert "sd_notify" in caplog.text
    vsock = Notifier({"NOTIFY_SOCKET": "vsock:2:1234"})
    assert not vsock.enabled and not vsock.ready()
    assert "vsock is not supported" in caplog.text
