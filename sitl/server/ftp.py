"""MAVFTP (FILE_TRANSFER_PROTOCOL) of the fake autopilot: the parameter file ``@PARAM/param.pck``.

Ground stations (MAVProxy, MissionPlanner, QGroundControl) download the parameters as
one packed file over MAVFTP first and fall back to PARAM_REQUEST_LIST only after a
timeout, so a vehicle that ignores FILE_TRANSFER_PROTOCOL costs them seconds at every
connect. The real firmware answers; so does this.

The server side follows ArduPilot's ``libraries/GCS_MAVLink/GCS_FTP.cpp`` as built into
ArduCopter 4.7.0-dev: one session for the whole vehicle (``ftp.current_session``, taken
from the client's OpenFileRO), a request on another session while a file is open and
active (a reply sent in the last ``SESSION_TIMEOUT_S``) is NACKed InvalidSession,
TerminateSession / ResetSessions of another session are ACKed and change nothing, a
repeated request (same sequence number) gets the last reply again, and a burst read
sends every block of the file in one go, the last one flagged ``burst_complete``,
followed by an EndOfFile NACK. Reply sequence numbers are the request's + 1.

The fake has no file system but the parameters: OpenFileRO of anything else is
FileNotFound, and the operations ArduPilot has for real files (ListDirectory,
CreateFile, WriteFile, CalcFileCRC32 ...) get the "Unsupported FTP" NACK ArduPilot
gives opcodes it does not know. No boot banner is sent on opening the parameter file
(the fake has none).

``@PARAM/param.pck[?start=N&count=C&withdefaults=1]`` is packed as
``libraries/AP_Filesystem/AP_Filesystem_Param.cpp`` packs it: a header (magic, count
in the file, total count), then per parameter a type/flags byte, a name-length byte
whose low nibble is the length shared with the previous name, the rest of the name,
the value, and the default after it when ``withdefaults=1`` and the value differs from
it. Zero pad bytes keep a value from straddling two reads, so the file depends on the
read size, which the first read fixes (another size is EINVAL). The defaults are the
values the vehicle booted with (ArduPilot's come from its defaults files); the values
are those at the first read. OpenFileRO reports ArduPilot's size estimate, 12 bytes a
parameter, not the packed size.
"""

from __future__ import annotations

import logging
import struct
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

logger = logging.getLogger(__name__)

# Opcodes (GCS_FTP.h FTP_OP).
OP_NONE = 0
OP_TERMINATE_SESSION = 1
OP_RESET_SESSIONS = 2
OP_OPEN_FILE_RO = 4
OP_READ_FILE = 5
OP_BURST_READ_FILE = 15
OP_ACK = 128
OP_NACK = 129

# Error codes (GCS_FTP.h FTP_ERROR).
ERR_FAIL = 1
ERR_FAIL_ERRNO = 2
ERR_INVALID_DATA_SIZE = 3
ERR_INVALID_SESSION = 4
ERR_END_OF_FILE = 6
ERR_FILE_NOT_FOUND = 10
EINVAL = 22

HEADER = struct.Struct("<HBBBBBxI")
"""seq, session, opcode, size, req_opcode, burst_complete, (pad), offset."""
PAYLOAD_LEN = 251
DATA_LEN = PAYLOAD_LEN - HEADER.size
SESSION_TIMEOUT_S = 3.0
"""FTP_SESSION_TIMEOUT: an open file idle this long may be taken over by a new session."""
BURST_BLOCKS = 500
"""Blocks a single BurstReadFile sends at most (``transfer_size``)."""

PARAM_FILE = "@PARAM/param.pck"
PARAM_MAGIC = 0x671B
PARAM_MAGIC_WITH_DEFAULTS = 0x671C
PARAM_FILE_HEADER = struct.Struct("<HHH")
BYTES_PER_PARAM_ESTIMATE = 12
# MAV_PARAM_TYPE -> (AP_Param type, struct format) of the packed file.
PACKED_TYPES = {
    mavlink.MAV_PARAM_TYPE_INT8: (1, "<b"),
    mavlink.MAV_PARAM_TYPE_INT16: (2, "<h"),
    mavlink.MAV_PARAM_TYPE_INT32: (3, "<i"),
    mavlink.MAV_PARAM_TYPE_REAL32: (4, "<f"),
}


class FtpError(Exception):
    """A request that ends in a NACK: ``code`` (FTP_ERROR) and the errno for FailErrno."""

    def __init__(self, code: int, errno: int | None = None):
        super().__init__(code, errno)
        self.code = code
        self.errno = errno

    def data(self) -> bytes:
        return bytes([self.code]) if self.errno is None else bytes([self.code, self.errno])


@dataclass
class Reply:
    seq: int
    session: int
    req_opcode: int
    sysid: int
    compid: int
    opcode: int = OP_ACK
    size: int = 0
    burst_complete: bool = False
    offset: int = 0
    data: bytes = b""

    def fail(self, error: FtpError) -> None:
        self.opcode = OP_NACK
        self.data = error.data()
        self.size = len(self.data)

    def payload(self) -> list[int]:
        head = HEADER.pack(
            self.seq & 0xFFFF,
            self.session,
            self.opcode,
            self.size,
            self.req_opcode,
            int(self.burst_complete),
            self.offset,
        )
        return list((head + self.data).ljust(PAYLOAD_LEN, b"\x00"))


class ParamFile:
    """``@PARAM/param.pck`` opened with its query (``start``, ``count``, ``withdefaults``)."""

    def __init__(self, params, defaults: dict[str, float], query: str):
        self.params = params
        self.defaults = defaults
        self.start, self.count, self.with_defaults = _parse_query(query)
        self.read_size: int | None = None
        self._blob: bytes | None = None

    def read(self, offset: int, count: int) -> bytes:
        """Up to ``count`` bytes at ``offset`` (b"" at the end), as AP_Filesystem_Param::read."""
        if self.read_size is None and count > 0:
            self.read_size = count
        if self.read_size is not None and count != self.read_size:
            raise FtpError(ERR_FAIL_ERRNO, EINVAL)
        if count == 0:
            return b""
        if self._blob is None:
            self._blob = self._pack()
        if self._blob is None:  # start beyond the last parameter: the header cannot be read
            if offset < PARAM_FILE_HEADER.size:
                raise FtpError(ERR_FAIL_ERRNO, EINVAL)
            return b""
        return self._blob[offset : offset + count]

    def _pack(self) -> bytes | None:
        names = self.params.names()
        total = len(names)
        if total <= self.start:
            return None
        selected = names[self.start :]
        if self.count:
            selected = selected[: self.count]
        magic = PARAM_MAGIC_WITH_DEFAULTS if self.with_defaults else PARAM_MAGIC
        out = bytearray()
        last_name = b""
        for name in selected:
            entry = self.params.entry(name)
            ap_type, fmt = PACKED_TYPES[entry.param_type]
            value = _packed_value(fmt, entry.value)
            default = _packed_value(fmt, self.defaults.get(name, entry.value))
            add_default = self.with_defaults and default != value
            encoded = name.encode("ascii")
            common = 0
            while common < min(len(encoded), len(last_name)) and encoded[common] == last_name[common]:
                common += 1
            if common == len(encoded):  # a name that is a prefix of the previous one
                common -= 1
            rest = encoded[common:]
            type_len = len(value)
            packed_len = type_len + len(rest) + 2 + (type_len if add_default else 0)
            if type_len > 1:
                end_mod = (len(out) + PARAM_FILE_HEADER.size + packed_len) % self.read_size
                if 0 < end_mod < type_len:
                    out += bytes(type_len - end_mod)
            out += bytes([ap_type | (int(add_default) << 4), common | ((len(rest) - 1) << 4)])
            out += rest + value + (default if add_default else b"")
            last_name = encoded
        return PARAM_FILE_HEADER.pack(magic, len(selected), total) + bytes(out)


class MavFtpServer:
    """The vehicle's MAVFTP server (one session), for :class:`~sitl.server.handler.MessageHandler`."""

    def __init__(self, server):
        self.server = server
        self.fw = server.firmware
        params = self.fw.params
        self.defaults = {name: params.get(name) for name in params.names()}
        self.file: ParamFile | None = None
        self.current_session = -1
        self.last_send_s = 0.0
        self.last_reply: Reply | None = None

    def handle(self, link, msg) -> None:
        """One FILE_TRANSFER_PROTOCOL request: its reply (or burst of replies) on ``link``."""
        payload = bytes(msg.payload)
        seq, session, opcode, size, _req, _burst, offset = HEADER.unpack_from(payload)
        data = payload[HEADER.size :]
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        last = self.last_reply
        if last is not None and (last.sysid, last.compid, last.session, last.seq) == (
            sysid,
            compid,
            session,
            (seq + 1) & 0xFFFF,
        ):
            self._send(link, last)  # the client missed our reply: the same again
            return
        reply = Reply((seq + 1) & 0xFFFF, session, opcode, sysid, compid)
        self.last_reply = reply
        try:
            if size > DATA_LEN:
                raise FtpError(ERR_INVALID_DATA_SIZE)
            if self._dispatch(link, reply, session, opcode, size, offset, data):
                return
        except FtpError as exc:
            reply.fail(exc)
        self._send(link, reply)

    def _dispatch(self, link, reply: Reply, session: int, opcode: int, size: int, offset: int, data: bytes) -> bool:
        """Fill ``reply``; True when there is nothing more to send (a burst, or an ACK/NACK eaten)."""
        now = self.fw.time_boot_s
        other = session != self.current_session
        if other and opcode in (OP_TERMINATE_SESSION, OP_RESET_SESSIONS):
            return False  # terminating a session that is not ours: ACK
        active = now - self.last_send_s < SESSION_TIMEOUT_S
        if self.file is not None and other:
            if active:
                raise FtpError(ERR_INVALID_SESSION)
            self._close()  # the old session went quiet: a new one takes over
        if opcode in (OP_ACK, OP_NACK):
            return True  # a reply sent to us: eaten
        if opcode == OP_NONE:
            return False
        if opcode in (OP_TERMINATE_SESSION, OP_RESET_SESSIONS):
            self._close()
            return False
        if opcode == OP_OPEN_FILE_RO:
            self._open(reply, session, size, data, now)
            return False
        if opcode == OP_READ_FILE:
            block = self._open_file().read(offset, min(DATA_LEN, size))
            if not block:
                raise FtpError(ERR_END_OF_FILE)
            reply.offset, reply.data, reply.size = offset, block, len(block)
            return False
        if opcode == OP_BURST_READ_FILE:
            return self._burst(link, reply, size, offset)
        self.fw.text(mavlink.MAV_SEVERITY_DEBUG, f"Unsupported FTP: {opcode}")
        raise FtpError(ERR_FAIL)

    def _open(self, reply: Reply, session: int, size: int, data: bytes, now: float) -> None:
        if self.file is not None and now - self.last_send_s > SESSION_TIMEOUT_S:
            self._close()  # the client never got our open reply and gave up
        if self.file is not None:
            raise FtpError(ERR_FAIL)
        name_len = data.find(b"\x00")
        name_len = len(data) if name_len < 0 else name_len
        if size == 0 or not (name_len == size or (size - name_len == 1 and data[-1] == 0)):
            raise FtpError(ERR_INVALID_DATA_SIZE)
        name = data[:name_len].decode("ascii", "replace")
        path, _, query = name.partition("?")
        if path != PARAM_FILE:
            raise FtpError(ERR_FILE_NOT_FOUND)
        params = self.fw.params
        self.file = ParamFile(params, self.defaults, query)
        self.current_session = session
        estimate = len(params) * BYTES_PER_PARAM_ESTIMATE
        reply.data, reply.size = struct.pack("<I", estimate), 4
        logger.debug("MAVFTP: %s opened in session %d", name, session)

    def _open_file(self) -> ParamFile:
        if self.file is None:
            raise FtpError(ERR_FILE_NOT_FOUND)
        return self.file

    def _burst(self, link, reply: Reply, size: int, offset: int) -> bool:
        """Every block from ``offset`` in one go; the caller sends a final NACK if any."""
        max_read = size or DATA_LEN
        file = self._open_file()
        count = min(DATA_LEN, max_read)
        for i in range(BURST_BLOCKS):
            block = file.read(offset + i * max_read, count)
            if not block:
                raise FtpError(ERR_END_OF_FILE)  # keeps the last offset and burst flag
            reply.opcode, reply.data, reply.size = OP_ACK, block, len(block)
            reply.offset = offset + i * max_read
            reply.burst_complete = len(block) < max_read or i == BURST_BLOCKS - 1
            self._send(link, reply)
            if len(block) < max_read:
                reply.offset += len(block)
            reply.seq = (reply.seq + 1) & 0xFFFF
        return True

    def _close(self) -> None:
        self.file = None
        self.current_session = -1

    def _send(self, link, reply: Reply) -> None:
        enc = self.server.telemetry.enc
        self.server.send(link, enc.file_transfer_protocol_encode(0, reply.sysid, reply.compid, reply.payload()))
        self.last_send_s = 0.0 if reply.req_opcode == OP_TERMINATE_SESSION else self.fw.time_boot_s


def _packed_value(fmt: str, value: float) -> bytes:
    return struct.pack(fmt, value if fmt == "<f" else int(value))


def _parse_query(query: str) -> tuple[int, int, bool]:
    """``start=N&count=C&withdefaults=B`` as AP_Filesystem_Param::open reads it; EINVAL when out of range."""
    start = count = 0
    with_defaults = False
    for item in query.split("&"):
        key, _, value = item.partition("=")
        number = _leading_int(value)
        if key == "start":
            start = number
        elif key == "count":
            count = number
        elif key == "withdefaults":
            if number > 1:
                raise FtpError(ERR_FAIL_ERRNO, EINVAL)
            with_defaults = number == 1
        else:
            continue
        if number >= 0xFFFF:
            raise FtpError(ERR_FAIL_ERRNO, EINVAL)
    return start, count, with_defaults


def _leading_int(text: str) -> int:
    """strtoul: the leading digits, 0 without any."""
    digits = ""
    for ch in text:
        if not ch.isdigit():
            break
        digits += ch
    return int(digits) if digits else 0
