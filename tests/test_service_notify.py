"""sd_notify over a real AF_UNIX datagram socket, path and abstract."""

from __future__ import annotations

import os

import pytest
from notify_listener import NotifyListener

from stwind_companion.service.notify import PINGS_PER_WATCHDOG_PERIOD, Notifier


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
