"""The real ArduCopter SITL binary as a child process, in a private network namespace.

ArduPilot's SITL (``./waf configure --board sitl && ./waf copter``) is the reference the
fake autopilot is held to and the real autopilot the companion is tested against. The
binary binds 0.0.0.0 on TCP 5760 + 10 I (SERIAL0), 5762 (SERIAL1) and 5763 (SERIAL2), so
it only ever runs inside a network namespace that has nothing but loopback:
:func:`private_network_namespace` moves the calling thread (and every process it starts
afterwards) into a fresh one, the equivalent of ``unshare -rn`` + ``ip link set lo up``.

Usage::

    with private_network_namespace():
        with ArduCopterSitl(find_arducopter(), workdir, {"GUID_OPTIONS": 8}) as sitl:
            conn = mavutil.mavlink_connection(sitl.url(0))

SITL waits for a connection on SERIAL0 before its clock starts; every timestamp it sends
is vehicle time, whatever ``speedup`` is.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import logging
import os
import shutil
import signal
import socket
import struct
import subprocess
import time
from pathlib import Path

log = logging.getLogger(__name__)

ENV_BINARY = "STWIND_ARDUCOPTER"
"""Environment variable naming the ``arducopter`` SITL binary."""

DEFAULTS_NAME = "copter.parm"
"""ArduPilot's SITL defaults (``Tools/autotest/default_params/copter.parm``), looked for
beside the binary."""

BASE_PORT = 5760

_CLONE_NEWNET = 0x40000000
_CLONE_NEWUSER = 0x10000000
_SIOCGIFFLAGS = 0x8913
_SIOCSIFFLAGS = 0x8914
_IFF_UP = 0x1


class SitlUnavailable(RuntimeError):
    """The binary, its defaults or a private network namespace cannot be had here."""


def find_arducopter(explicit: str | os.PathLike | None = None, fallbacks: tuple = ()) -> Path:
    """The SITL binary: ``explicit``, else ``$STWIND_ARDUCOPTER``, else the first fallback
    that exists. Raises :class:`SitlUnavailable` saying where it looked."""
    candidates = [c for c in (explicit, os.environ.get(ENV_BINARY), *fallbacks) if c]
    for candidate in candidates:
        path = Path(candidate)
        if path.is_file() and os.access(path, os.X_OK):
            return path.resolve()
    where = ", ".join(str(c) for c in candidates) or "nowhere"
    raise SitlUnavailable(f"no executable ArduCopter SITL binary (set {ENV_BINARY}; looked at {where})")


def _libc():
    return ctypes.CDLL(None, use_errno=True)


def _bring_loopback_up() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        ifreq = struct.pack("16sH22x", b"lo", 0)
        flags = struct.unpack("16sH22x", fcntl.ioctl(s.fileno(), _SIOCGIFFLAGS, ifreq))[1]
        fcntl.ioctl(s.fileno(), _SIOCSIFFLAGS, struct.pack("16sH22x", b"lo", flags | _IFF_UP))


def _write(path: str, text: str) -> None:
    with open(path, "w") as f:
        f.write(text)


@contextlib.contextmanager
def private_network_namespace():
    """Run the body (this thread, and the processes it starts) in a fresh network
    namespace holding only an up loopback; back in the original one afterwards where the
    kernel allows (as root). As non-root a user namespace is created too (``unshare -rn``),
    which needs a single-threaded process; there is no way back out of it.

    Raises :class:`SitlUnavailable` where namespaces are not permitted."""
    libc = _libc()
    original = None
    if os.geteuid() == 0:
        original = os.open("/proc/thread-self/ns/net", os.O_RDONLY)
        flags = _CLONE_NEWNET
    else:
        flags = _CLONE_NEWNET | _CLONE_NEWUSER
    uid, gid = os.getuid(), os.getgid()
    if libc.unshare(flags) != 0:
        err = ctypes.get_errno()
        if original is not None:
            os.close(original)
        raise SitlUnavailable(f"cannot create a private network namespace: unshare: {os.strerror(err)}")
    try:
        if flags & _CLONE_NEWUSER:
            _write("/proc/self/setgroups", "deny")
            _write("/proc/self/uid_map", f"0 {uid} 1")
            _write("/proc/self/gid_map", f"0 {gid} 1")
        _bring_loopback_up()
        yield
    finally:
        if original is not None:
            if libc.setns(original, _CLONE_NEWNET) != 0:
                log.warning("could not return to the original network namespace: %s", os.strerror(ctypes.get_errno()))
            os.close(original)


def write_params(path: Path, params: dict[str, float]) -> Path:
    """A parameter file in ArduPilot's ``NAME VALUE`` format."""
    path.write_text("".join(f"{name} {float(value):.9g}\n" for name, value in params.items()))
    return path


class ArduCopterSitl:
    """One ``arducopter`` process in ``workdir`` (its eeprom.bin and logs/ go there).

    ``params`` is written as a second defaults file after ArduPilot's ``copter.parm``;
    ``-w`` wipes the eeprom so every start begins from those defaults. The process is
    killed by its PID on :meth:`stop` (also on ``__exit__`` and on garbage collection).
    """

    def __init__(
        self,
        binary: Path,
        workdir: Path,
        params: dict[str, float] | None = None,
        *,
        speedup: float = 5.0,
        model: str = "+",
        instance: int = 0,
        defaults: Path | None = None,
        scripts: tuple[Path, ...] = (),
    ):
        self.binary = Path(binary)
        self.scripts = tuple(Path(p) for p in scripts)
        """Lua scripts for ``scripts/`` beside the firmware (they run with SCR_ENABLE 1)."""
        self.workdir = Path(workdir)
        self.params = dict(params or {})
        self.speedup = float(speedup)
        self.model = model
        self.instance = int(instance)
        self.defaults = Path(defaults) if defaults else self.binary.parent / DEFAULTS_NAME
        if not self.defaults.is_file():
            raise SitlUnavailable(f"ArduPilot's SITL defaults {self.defaults} are missing")
        self.process: subprocess.Popen | None = None
        self._output = None

    def port(self, serial: int) -> int:
        """TCP port of SERIAL0 / 1 / 2 (5760, 5762, 5763 for instance 0)."""
        offset = {0: 0, 1: 2, 2: 3}[serial]
        return BASE_PORT + 10 * self.instance + offset

    def url(self, serial: int = 0) -> str:
        return f"tcp:127.0.0.1:{self.port(serial)}"

    @property
    def log_dir(self) -> Path:
        return self.workdir / "logs"

    def dataflash_logs(self) -> list[Path]:
        """The DataFlash logs written so far, oldest first."""
        return sorted(self.log_dir.glob("*.BIN"))

    def start(self, timeout_s: float = 30.0) -> ArduCopterSitl:
        """Start the process and wait until SERIAL0 accepts connections."""
        self.workdir.mkdir(parents=True, exist_ok=True)
        if self.scripts:
            (self.workdir / "scripts").mkdir(exist_ok=True)
            for script in self.scripts:
                shutil.copy(script, self.workdir / "scripts" / script.name)
        extra = write_params(self.workdir / "test.parm", self.params)
        defaults = f"{self.defaults},{extra}"
        cmd = [
            str(self.binary),
            "-w",
            "--model",
            self.model,
            "--speedup",
            f"{self.speedup:g}",
            "--defaults",
            defaults,
            f"-I{self.instance}",
        ]
        self._output = open(self.workdir / "sitl.out", "wb")
        log.info("starting %s in %s", " ".join(cmd), self.workdir)
        self.process = subprocess.Popen(
            cmd,
            cwd=self.workdir,
            stdout=self._output,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                self.stop()
                raise SitlUnavailable(f"ArduCopter SITL exited with {self.process.returncode}: {self.output_tail()}")
            if self._listening(self.port(0)):
                return self
            time.sleep(0.05)
        self.stop()
        raise SitlUnavailable(f"ArduCopter SITL did not listen on {self.port(0)} within {timeout_s:g} s")

    def _listening(self, port: int) -> bool:
        # /proc/net/tcp lists listening sockets without connecting (a connection on
        # SERIAL0 would start SITL's clock before the caller is ready).
        needle = f":{port:04X} "
        try:
            with open("/proc/net/tcp") as f:
                return any(needle in line and line.split()[3] == "0A" for line in f)
        except OSError:
            return False

    def output_tail(self, lines: int = 20) -> str:
        try:
            return "\n".join((self.workdir / "sitl.out").read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""

    def running(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def stop(self) -> None:
        """Kill SITL by its PID (its whole process group) and reap it."""
        if self.process is not None and self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(timeout=10)
        if self._output is not None:
            self._output.close()
            self._output = None

    def __enter__(self) -> ArduCopterSitl:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def __del__(self):
        with contextlib.suppress(Exception):
            self.stop()


def copy_logs(sitl: ArduCopterSitl, destination: Path) -> list[Path]:
    """Copy SITL's DataFlash logs to ``destination`` (kept after the workdir goes)."""
    destination.mkdir(parents=True, exist_ok=True)
    return [Path(shutil.copy2(p, destination / p.name)) for p in sitl.dataflash_logs()]
