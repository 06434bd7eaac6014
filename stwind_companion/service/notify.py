"""sd_notify(3) over ``$NOTIFY_SOCKET``, and the watchdog period.

A few lines instead of a dependency: systemd's notification protocol is one datagram
per message on an AF_UNIX socket named by ``$NOTIFY_SOCKET``, a filesystem path or,
with a leading ``@``, an abstract-namespace name (sd_notify(3), "Notes"). The payload
is newline-separated ``KEY=VALUE`` assignments: ``READY=1``, ``STATUS=...``,
``WATCHDOG=1``, ``STOPPING=1``.

Without ``$NOTIFY_SOCKET`` (run from a shell, tests) every call is a no-op. A socket
that cannot be reached is logged once and then ignored: a notification must never stop
the control loop.

The watchdog is enabled when ``$WATCHDOG_USEC`` is set and ``$WATCHDOG_PID`` is unset
or ours (sd_watchdog_enabled(3)). :meth:`Notifier.watchdog_if_due` pings every
``WatchdogSec / PINGS_PER_WATCHDOG_PERIOD`` of wall time (systemd's watchdog runs on
CLOCK_MONOTONIC, whatever a simulator's speed-up), so pings arrive at least twice per
``WatchdogSec`` with a margin for a slow loop iteration.
"""

from __future__ import annotations

import logging
import os
import socket
import time
from collections.abc import Callable, Mapping

log = logging.getLogger(__name__)

PINGS_PER_WATCHDOG_PERIOD = 4
"""systemd recommends pinging at half the period; a quarter leaves one late iteration's slack."""

STATUS_MAX_CHARS = 200
"""STATUS= is shown on one line of ``systemctl status``; longer texts are cut."""


class Notifier:
    """Sends sd_notify messages; every method is a no-op outside systemd.

    ``environ`` defaults to ``os.environ``; ``clock`` (wall seconds, monotonic) to
    :func:`time.monotonic`. ``sent`` counts the datagrams actually delivered.
    """

    def __init__(self, environ: Mapping[str, str] | None = None, clock: Callable[[], float] = time.monotonic):
        env = os.environ if environ is None else environ
        self.clock = clock
        self.address = _socket_address(env.get("NOTIFY_SOCKET", ""))
        self.watchdog_period_s = _watchdog_period_s(env)
        self.sent = 0
        self._socket: socket.socket | None = None
        self._broken = False
        self._next_ping = -float("inf")

    @property
    def enabled(self) -> bool:
        return self.address is not None and not self._broken

    @property
    def watchdog_enabled(self) -> bool:
        return self.enabled and self.watchdog_period_s is not None

    @property
    def ping_interval_s(self) -> float | None:
        return None if self.watchdog_period_s is None else self.watchdog_period_s / PINGS_PER_WATCHDOG_PERIOD

    def notify(self, *assignments: str) -> bool:
        """Send ``KEY=VALUE`` lines in one datagram; True if delivered."""
        if not self.enabled:
            return False
        payload = "\n".join(assignments).encode("utf-8", errors="replace")
        try:
            if self._socket is None:
                self._socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
            self._socket.sendto(payload, self.address)
        except OSError as exc:
            self._broken = True
            log.warning("sd_notify to %r failed (%s): notifications off", self.address, exc)
            self.close()
            return False
        self.sent += 1
        return True

    def ready(self, status: str | None = None) -> bool:
        return self.notify("READY=1", *_status_lines(status))

    def status(self, text: str) -> bool:
        return self.notify(*_status_lines(text))

    def stopping(self, status: str | None = None) -> bool:
        return self.notify("STOPPING=1", *_status_lines(status))

    def watchdog(self) -> bool:
        """WATCHDOG=1 now (also when not due)."""
        if not self.watchdog_enabled:
            return False
        self._next_ping = self.clock() + self.ping_interval_s
        return self.notify("WATCHDOG=1")

    def watchdog_if_due(self) -> bool:
        """WATCHDOG=1 if a ping interval has passed since the last one: call from every loop turn."""
        if not self.watchdog_enabled or self.clock() < self._next_ping:
            return False
        return self.watchdog()

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close()
            self._socket = None


def _status_lines(text: str | None) -> tuple[str, ...]:
    if not text:
        return ()
    one_line = " ".join(str(text).split())
    return ("STATUS=" + one_line[:STATUS_MAX_CHARS],)


def _socket_address(value: str) -> str | bytes | None:
    """``$NOTIFY_SOCKET`` -> an AF_UNIX address: path, or abstract (``@name`` -> ``\\0name``)."""
    if not value:
        return None
    if value.startswith("@"):
        return b"\0" + value[1:].encode()
    if value.startswith("/"):
        return value
    log.warning(
        "NOTIFY_SOCKET %r is neither a path nor an abstract @name (vsock is not supported): notifications off", value
    )
    return None


def _watchdog_period_s(env: Mapping[str, str]) -> float | None:
    """WatchdogSec from ``$WATCHDOG_USEC`` if the watchdog is meant for this process."""
    usec = env.get("WATCHDOG_USEC", "")
    if not usec:
        return None
    pid = env.get("WATCHDOG_PID", "")
    if pid and pid != str(os.getpid()):
        return None
    try:
        value = int(usec)
    except ValueError:
        log.warning("WATCHDOG_USEC %r is not an integer: watchdog pings off", usec)
        return None
    return value * 1e-6 if value > 0 else None
