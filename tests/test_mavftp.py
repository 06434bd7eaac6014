"""MAVFTP beside the fake autopilot and against the real firmware, as a ground station uses it.

The same ``@PARAM/param.pck`` requests (and the awkward ones: another session, a repeated
sequence number, a second read size, reads past the end) get the same replies from the
fake and from ArduCopter SITL, and pymavlink's own decoder reads both files into the same
names for the parameters both have. MAVProxy's own parameter download over it is in
tests/test_mavproxy.py.
"""

from __future__ import annotations

import struct

import pytest
from pacing import paced
from pymavlink.mavftp import MAVFTP
from sitl_client import Client, fast_config

from sitl.server import FakeAutopilot, ftp

SESSION = 7
OTHER_SESSION = 8
FAKE_ONLY_PARAMS = {"SYSID_THISMAV", "SIM_WIND_FORCE", "SIM_WIND_FDIR"}
"""The only names of the fake ArduCopter 4.7 may lack: the sysid under its pre-4.7 name
(4.7 calls it MAV_SYSID), and the paper's wind force, which is not ArduPilot's."""


# --- a raw MAVFTP client ---------------------------------------------------------------


class RawFtp:
    """FILE_TRANSFER_PROTOCOL requests to (1, 1), one at a time, replies as dicts."""

    def __init__(self, client: Client):
        self.client = client

    def request(
        self,
        seq: int,
        session: int,
        opcode: int,
        size: int = 0,
        offset: int = 0,
        data: bytes = b"",
        burst: bool = False,
    ) -> list[dict]:
        """Send one request; its reply, or for a burst every reply up to the closing NACK."""
        head = ftp.HEADER.pack(seq, session, opcode, size, 0, 0, offset)
        self.client.mav.file_transfer_protocol_send(0, 1, 1, list((head + data).ljust(ftp.PAYLOAD_LEN, b"\x00")))
        replies = []
        while True:
            msg = self.client.recv("FILE_TRANSFER_PROTOCOL", 5.0)
            assert msg is not None, f"no reply to opcode {opcode} (seq {seq})"
            reply = _parse(msg)
            if reply["req_opcode"] != opcode:
                continue  # a late duplicate of an earlier reply
            replies.append(reply)
            if not burst or reply["opcode"] == ftp.OP_NACK:
                return replies

    def open(self, seq: int, session: int, name: str) -> dict:
        encoded = name.encode("ascii")
        (reply,) = self.request(seq, session, ftp.OP_OPEN_FILE_RO, len(encoded), data=encoded)
        return reply


def _parse(msg) -> dict:
    payload = bytes(msg.payload)
    seq, session, opcode, size, req_opcode, burst, offset = ftp.HEADER.unpack_from(payload)
    data = payload[ftp.HEADER.size : ftp.HEADER.size + size]
    return {
        "seq": seq,
        "session": session,
        "opcode": opcode,
        "size": size,
        "req_opcode": req_opcode,
        "burst": burst,
        "offset": offset,
        "data": data,
        "target": (msg.target_system, msg.target_component),
    }


def _nack(reply: dict) -> tuple[int, ...] | None:
    return tuple(reply["data"]) if reply["opcode"] == ftp.OP_NACK else None


def download_params(
    raw: RawFtp, seq: int, session: int, name: str, block: int = ftp.DATA_LEN
) -> tuple[bytes, list[dict]]:
    """OpenFileRO + one BurstReadFile: the file's bytes and the burst's replies (asserted
    as ArduPilot sends them)."""
    opened = raw.open(seq, session, name)
    assert opened["opcode"] == ftp.OP_ACK and opened["size"] == 4, opened
    assert (opened["seq"], opened["session"], opened["target"]) == (seq + 1, session, (255, 190))
    replies = raw.request(seq + 2, session, ftp.OP_BURST_READ_FILE, block % ftp.DATA_LEN, burst=True)
    *blocks, end = replies
    assert _nack(end) == (ftp.ERR_END_OF_FILE,) and end["burst"] == 1
    assert [r["seq"] for r in replies] == list(range(seq + 3, seq + 3 + len(replies)))
    assert [r["offset"] for r in blocks] == [i * block for i in range(len(blocks))]
    assert all(r["size"] == block and not r["burst"] for r in blocks[:-1])
    assert 0 < blocks[-1]["size"] <= block and blocks[-1]["burst"] == (blocks[-1]["size"] < block)
    data = b"".join(r["data"] for r in blocks)
    assert end["offset"] == len(data)
    estimate = struct.unpack("<I", opened["data"])[0]
    total = struct.unpack_from("<HHH", data)[2]
    assert estimate == ftp.BYTES_PER_PARAM_ESTIMATE * total  # the size OpenFileRO reports is ArduPilot's estimate
    return data, replies


def ftp_script(client: Client):
    """Every MAVFTP behaviour a ground station meets, asserted; returns the names in the
    parameter file and pymavlink's decoding of it."""
    raw = RawFtp(client)
    data, burst = download_params(raw, 0, SESSION, "@PARAM/param.pck?withdefaults=1")
    pdata = MAVFTP.ftp_param_decode(data)
    magic, count, total = struct.unpack_from("<HHH", data)
    assert pdata is not None and (magic, count) == (ftp.PARAM_MAGIC_WITH_DEFAULTS, total) and len(pdata.params) == total
    assert len(pdata.defaults) == total
    names = [name.decode() for name, _, _ in pdata.params]

    # A single read size per open file: another one is EINVAL; the first one again reads the same block.
    (reply,) = raw.request(20, SESSION, ftp.OP_READ_FILE, 100, offset=0)
    assert (_nack(reply), reply["seq"]) == ((ftp.ERR_FAIL_ERRNO, ftp.EINVAL), 21)
    (reply,) = raw.request(22, SESSION, ftp.OP_READ_FILE, ftp.DATA_LEN, offset=ftp.DATA_LEN)
    assert (reply["opcode"], reply["offset"], reply["data"]) == (ftp.OP_ACK, ftp.DATA_LEN, burst[1]["data"])
    (again,) = raw.request(22, SESSION, ftp.OP_READ_FILE, ftp.DATA_LEN, offset=ftp.DATA_LEN)
    assert again == reply  # a repeated sequence number: the last reply again
    (reply,) = raw.request(24, SESSION, ftp.OP_READ_FILE, ftp.DATA_LEN, offset=100000)
    assert (_nack(reply), reply["offset"]) == ((ftp.ERR_END_OF_FILE,), 0)

    # One session: a second open fails, another session is refused while this one is active,
    # and resetting another session changes nothing.
    assert _nack(raw.open(26, SESSION, "@PARAM/param.pck")) == (ftp.ERR_FAIL,)
    assert _nack(raw.open(28, OTHER_SESSION, "@PARAM/param.pck")) == (ftp.ERR_INVALID_SESSION,)
    (reply,) = raw.request(30, OTHER_SESSION, ftp.OP_NONE)
    assert _nack(reply) == (ftp.ERR_INVALID_SESSION,)
    (reply,) = raw.request(32, OTHER_SESSION, ftp.OP_RESET_SESSIONS)
    assert reply["opcode"] == ftp.OP_ACK
    (reply,) = raw.request(34, SESSION, ftp.OP_READ_FILE, ftp.DATA_LEN, offset=0)
    assert reply["data"] == burst[0]["data"]
    (reply,) = raw.request(36, SESSION, ftp.OP_TERMINATE_SESSION)
    assert (reply["opcode"], reply["seq"]) == (ftp.OP_ACK, 37)
    (reply,) = raw.request(38, SESSION, ftp.OP_READ_FILE, ftp.DATA_LEN, offset=0)
    assert _nack(reply) == (ftp.ERR_FILE_NOT_FOUND,)
    (reply,) = raw.request(40, SESSION, ftp.OP_TERMINATE_SESSION)
    assert reply["opcode"] == ftp.OP_ACK

    # Names: no such file; a bad query.
    assert _nack(raw.open(42, OTHER_SESSION, "@PARAM/nosuch")) == (ftp.ERR_FILE_NOT_FOUND,)
    assert _nack(raw.open(44, OTHER_SESSION, "@PARAM/param.pck?withdefaults=2")) == (ftp.ERR_FAIL_ERRNO, ftp.EINVAL)

    # A slice without defaults, read in 80-byte blocks (pymavlink's default burst size).
    part, _ = download_params(raw, 50, OTHER_SESSION, "@PARAM/param.pck?start=5&count=3", block=80)
    sliced = MAVFTP.ftp_param_decode(part)
    assert struct.unpack_from("<HHH", part) == (ftp.PARAM_MAGIC, 3, total)
    assert [name.decode() for name, _, _ in sliced.params] == names[5:8] and sliced.defaults is None
    (reply,) = raw.request(70, OTHER_SESSION, ftp.OP_TERMINATE_SESSION)
    assert reply["opcode"] == ftp.OP_ACK
    return names, pdata


def _fake_param_types(fa) -> dict[str, int]:
    params = fa.firmware.params
    return {name: ftp.PACKED_TYPES[params.entry(name).param_type][0] for name in params.names()}


def test_fake_serves_the_parameter_file_over_mavftp():
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=paced(5.0)) as fa:
        client = Client(fa.port)
        names, pdata = ftp_script(client)
        client.close()
        assert fa.error is None
    assert names == fa.firmware.params.names()
    values = {name.decode(): (value, ptype) for name, value, ptype in pdata.params}
    assert values["ANGLE_MAX"] == (fa.firmware.params.get("ANGLE_MAX"), 2)  # INT16, in cdeg
    assert values["GUID_TIMEOUT"][1] == 4 and values["GUID_TIMEOUT"][0] == pytest.approx(
        fa.firmware.params.get("GUID_TIMEOUT")
    )


def test_fake_parameter_file_values_and_defaults():
    """Values at the first read, defaults the boot values, pads where a value would straddle a read."""
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=paced(5.0)) as fa:
        client = Client(fa.port)
        assert client.set_param("GUID_OPTIONS", 8) == 8
        assert client.set_param("GUID_TIMEOUT", 1.5) == 1.5
        data, _ = download_params(RawFtp(client), 0, SESSION, "@PARAM/param.pck?withdefaults=1", block=16)
        client.close()
    pdata = MAVFTP.ftp_param_decode(data)
    values = {name.decode(): value for name, value, _ in pdata.params}
    defaults = {name.decode(): value for name, value, _ in pdata.defaults}
    assert (values["GUID_OPTIONS"], defaults["GUID_OPTIONS"]) == (8, 0)
    assert (values["GUID_TIMEOUT"], defaults["GUID_TIMEOUT"]) == (1.5, 3.0)
    changed = {name for name in values if values[name] != defaults[name]}
    assert changed == {"GUID_OPTIONS", "GUID_TIMEOUT"}
    # 16-byte reads: names are cut anywhere, the last value of an entry never: pad bytes
    # in front of the entry move it past the block boundary (AP_Filesystem_Param::pack_param).
    tails, pads = _entry_tails(data)
    assert len(tails) == len(pdata.params) and pads > 0
    assert all(start // 16 == (end - 1) // 16 for start, end in tails)


def _entry_tails(blob: bytes) -> tuple[list[tuple[int, int]], int]:
    """(start, end) file offsets of the last value (the default, if any) of every entry
    in a packed parameter file, and the number of pad bytes."""
    sizes = {1: 1, 2: 2, 3: 4, 4: 4}
    out, i, pads = [], 6, 0
    while i < len(blob):
        if blob[i] == 0:
            i, pads = i + 1, pads + 1
            continue
        ptype, plen = blob[i], blob[i + 1]
        size = sizes[ptype & 0x0F]
        end = i + 2 + (plen >> 4) + 1 + size * (2 if ptype >> 4 else 1)
        out.append((end - size, end))
        i = end
    return out, pads


@pytest.mark.real_sitl
def test_real_firmware_answers_the_same_mavftp_script(real_sitl):
    sitl = real_sitl({})
    client = Client(sitl.url(0))
    assert client.recv("HEARTBEAT", 20.0) is not None
    names, pdata = ftp_script(client)
    client.close()
    real_types = {name.decode(): ptype for name, _, ptype in pdata.params}
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=paced(5.0)) as fa:
        fake_client = Client(fa.port)
        fake_names, fake_pdata = ftp_script(fake_client)
        fake_client.close()
    fake_types = {name.decode(): ptype for name, _, ptype in fake_pdata.params}
    assert set(fake_names) - set(names) <= FAKE_ONLY_PARAMS
    common = set(fake_names) & set(names)
    assert len(common) >= len(fake_names) - len(FAKE_ONLY_PARAMS)
    assert {name: fake_types[name] for name in common} == {name: real_types[name] for name in common}
