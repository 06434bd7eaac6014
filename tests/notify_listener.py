"""The service manager's end of sd_notify for the tests: a datagram socket that records
what the companion tells systemd."""

from __future__ import annotations

import socket
import threading
import time
import uuid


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
