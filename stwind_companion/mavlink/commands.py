"""Commands to the autopilot as confirmed transactions (docs/arducopter.md#modes-and-mode-changes).

A :class:`Transaction` sends a request, watches the incoming messages for its
confirmation (COMMAND_ACK, then HEARTBEAT for mode and arming changes, PARAM_VALUE for
parameters), re-sends after ``timeout_s`` up to ``retries`` times and ends DONE or
FAILED with a message saying what happened, including the autopilot's own STATUSTEXTs
("PreArm: ...", "Mode change failed ...") that arrived meanwhile.

Transactions never block: the owner feeds them every message (``on_message``) and polls
them (``poll``) from its loop, so telemetry, the wind estimate and the heartbeat keep
going while a command is pending. :func:`run_blocking` drives one to completion for the
set-up phase.

The facts they encode (reference): DO_SET_MODE is ACKed and the mode shows in the next
HEARTBEAT's custom_mode, which must be checked (an ACKed change did not stick on a
booting firmware); the legacy SET_MODE message gets no ACK on real ArduCopter (fallback
after unanswered DO_SET_MODE tries); ARM answers ACCEPTED also when already armed;
PARAM_REQUEST_READ of an unknown name gets no reply at all; SET_MESSAGE_INTERVAL answers
DENIED for unknown ids or impossible intervals.
"""

from __future__ import annotations

import enum
import logging
import math
from typing import Self, TypeVar

from stwind_companion.copter_modes import mode_name
from stwind_companion.mavlink.link import LinkError

log = logging.getLogger(__name__)

MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
FORCE_DISARM_MAGIC = 21196
MAV_RESULT = {
    0: "ACCEPTED",
    1: "TEMPORARILY_REJECTED",
    2: "DENIED",
    3: "UNSUPPORTED",
    4: "FAILED",
    5: "IN_PROGRESS",
    6: "CANCELLED",
}
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_PARAM_TYPE_REAL32 = 9


class TxStatus(enum.Enum):
    PENDING = "pending"
    DONE = "done"
    FAILED = "failed"


class CommandFailed(RuntimeError):
    """A transaction ended FAILED; the message is meant for the user."""


class Transaction:
    """Base: send, wait for confirmation, re-send on timeout, fail clearly."""

    failure_log_level = logging.WARNING
    """How loudly a failure is logged: a failure is news, unless the subclass expects it."""

    def __init__(self, description: str, timeout_s: float, retries: int):
        self.description = description
        self.timeout_s = timeout_s
        self.retries = retries
        self.status = TxStatus.PENDING
        self.error: str | None = None
        self.attempts = 0
        self.started_at: float | None = None
        self._deadline = math.inf
        self._texts: list[str] = []

    # subclasses: _send(link) and on_message(msg, now)

    def start(self, link, now: float) -> Self:
        self.started_at = now
        self._attempt(link, now)
        return self

    def _attempt(self, link, now: float) -> None:
        self.attempts += 1
        self._deadline = now + self.timeout_s
        self._send(link)

    def _send(self, link) -> None:
        raise NotImplementedError

    def on_message(self, msg, now: float) -> None:
        if msg.get_type() == "STATUSTEXT":
            self._texts.append(str(msg.text))

    def poll(self, link, now: float) -> TxStatus:
        if self.status is TxStatus.PENDING and now >= self._deadline:
            self._expired(link, now)
        return self.status

    def _expired(self, link, now: float) -> None:
        if self.attempts <= self.retries:
            log.info(
                "%s: no confirmation after %.1f s, re-sending (try %d of %d)",
                self.description,
                self.timeout_s,
                self.attempts + 1,
                self.retries + 1,
            )
            self._attempt(link, now)
        else:
            self.fail(self._timeout_reason())

    def _timeout_reason(self) -> str:
        return f"no confirmation after {self.attempts} tries"

    @property
    def pending(self) -> bool:
        return self.status is TxStatus.PENDING

    def done(self) -> None:
        if self.status is TxStatus.PENDING:
            self.status = TxStatus.DONE
            log.info("%s: confirmed", self.description)

    def cancel(self, reason: str) -> None:
        """Stop re-sending now (the owner no longer wants the effect); ends FAILED."""
        if self.status is TxStatus.PENDING:
            self.error = f"{self.description}: cancelled ({reason})"
            self.status = TxStatus.FAILED
            log.info("%s", self.error)

    def fail(self, reason: str) -> None:
        if self.status is not TxStatus.PENDING:
            return
        texts = [t for t in self._texts if t]
        self.error = f"{self.description}: {reason}" + (f" (autopilot said: {'; '.join(texts[-3:])})" if texts else "")
        self.status = TxStatus.FAILED
        log.log(self.failure_log_level, "%s", self.error)


TxT = TypeVar("TxT", bound=Transaction)
"""Any transaction kind: submit/execute hand back the same kind (a ParamRead with its value)."""


class CommandLong(Transaction):
    """COMMAND_LONG answered by COMMAND_ACK; optional confirmation step afterwards."""

    def __init__(self, command: int, params: tuple[float, ...], description: str, timeout_s: float, retries: int):
        super().__init__(description, timeout_s, retries)
        self.command = command
        self.params = params
        self.result: int | None = None
        self.acked = False
        self._source = (0, 0)

    def _send(self, link) -> None:
        self._source = (link.source_system, link.source_component)
        link.command_long(self.command, self.params, confirmation=min(255, self.attempts - 1))

    def on_message(self, msg, now: float) -> None:
        super().on_message(msg, now)
        if msg.get_type() != "COMMAND_ACK" or msg.command != self.command or not self.pending:
            return
        if not self._for_us(msg):
            return  # the answer to someone else's command (ArduPilot addresses ACKs)
        self.result = int(msg.result)
        if self.result == MAV_RESULT_IN_PROGRESS:
            self._deadline = now + self.timeout_s
        elif self.result == MAV_RESULT_ACCEPTED:
            self.acked = True
            self._accepted(now)
        elif self.result == MAV_RESULT_TEMPORARILY_REJECTED:
            pass  # the timeout re-sends it
        else:
            self.fail(f"{MAV_RESULT.get(self.result, self.result)}")

    def _accepted(self, now: float) -> None:
        self.done()

    def _for_us(self, msg) -> bool:
        ts, tc = getattr(msg, "target_system", 0), getattr(msg, "target_component", 0)
        return ts in (0, self._source[0]) and tc in (0, self._source[1])

    def _timeout_reason(self) -> str:
        return (
            f"no COMMAND_ACK after {self.attempts} tries"
            if not self.acked
            else f"not confirmed after {self.attempts} tries"
        )


class HeartbeatConfirmed(CommandLong):
    """A command whose effect shows in the autopilot's HEARTBEAT (mode, armed flag).

    Done when a heartbeat received after the latest send shows the effect; the ACK only
    rejects early (DENIED, FAILED) or extends the wait to ``confirm_timeout_s``.
    """

    def __init__(self, command, params, description, timeout_s, retries, confirm_timeout_s: float, decoder):
        super().__init__(command, params, description, timeout_s, retries)
        self.confirm_timeout_s = confirm_timeout_s
        self.decoder = decoder
        self._beats_at_send = 0

    def _attempt(self, link, now: float) -> None:
        self._beats_at_send = self.decoder.heartbeat_count
        super()._attempt(link, now)

    def _confirmed(self, status) -> bool:
        raise NotImplementedError

    def _accepted(self, now: float) -> None:
        self._deadline = max(self._deadline, now + self.confirm_timeout_s)

    def on_message(self, msg, now: float) -> None:
        super().on_message(msg, now)
        if msg.get_type() == "HEARTBEAT" and self.pending:
            status = self.decoder.status
            if status is not None and status.count > self._beats_at_send and self._confirmed(status):
                self.done()


class SetMode(HeartbeatConfirmed):
    """DO_SET_MODE(custom mode), confirmed by HEARTBEAT.custom_mode (docs/arducopter.md#modes-and-mode-changes).

    When no try got any COMMAND_ACK, one legacy SET_MODE message is sent (real
    ArduCopter changes mode on it without an ACK) and a heartbeat alone confirms.
    """

    def __init__(self, custom_mode: int, timeout_s: float, retries: int, confirm_timeout_s: float, decoder):
        super().__init__(
            MAV_CMD_DO_SET_MODE,
            (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode),
            f"set mode {mode_name(custom_mode)}",
            timeout_s,
            retries,
            confirm_timeout_s,
            decoder,
        )
        self.custom_mode = custom_mode
        self.legacy_sent = False

    def _confirmed(self, status) -> bool:
        return status.custom_mode == self.custom_mode

    def _expired(self, link, now: float) -> None:
        if self.attempts > self.retries and not self.acked and not self.legacy_sent:
            log.info("%s: no COMMAND_ACK, trying the legacy SET_MODE message", self.description)
            self.legacy_sent = True
            self._beats_at_send = self.decoder.heartbeat_count
            self._deadline = now + self.confirm_timeout_s
            link.mav.set_mode_send(link.target_system, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, self.custom_mode)
            return
        super()._expired(link, now)

    def _timeout_reason(self) -> str:
        shown = self.decoder.status.mode if self.decoder.status else "no heartbeat"
        return f"{super()._timeout_reason()}; HEARTBEAT shows {shown}"


class ArmDisarm(HeartbeatConfirmed):
    """COMPONENT_ARM_DISARM, confirmed by a HEARTBEAT with the armed flag as asked."""

    def __init__(
        self, arm: bool, timeout_s: float, retries: int, confirm_timeout_s: float, decoder, force: bool = False
    ):
        params = (1.0 if arm else 0.0, float(FORCE_DISARM_MAGIC) if force else 0.0)
        what = ("arm" if arm else "disarm") + (" (forced)" if force else "")
        super().__init__(MAV_CMD_COMPONENT_ARM_DISARM, params, what, timeout_s, retries, confirm_timeout_s, decoder)
        self.arm = arm

    def _confirmed(self, status) -> bool:
        return status.armed == self.arm


class ParamRead(Transaction):
    """PARAM_REQUEST_READ by name, answered by PARAM_VALUE of that name."""

    def __init__(self, name: str, timeout_s: float, retries: int):
        super().__init__(f"read {name}", timeout_s, retries)
        self.name = name
        self.value: float | None = None
        self.param_type: int | None = None

    def _send(self, link) -> None:
        link.mav.param_request_read_send(link.target_system, link.target_component, self.name.encode("ascii"), -1)

    def on_message(self, msg, now: float) -> None:
        super().on_message(msg, now)
        if msg.get_type() == "PARAM_VALUE" and str(msg.param_id) == self.name and self.pending:
            self.value = float(msg.param_value)
            self.param_type = int(msg.param_type)
            self.done()

    def _timeout_reason(self) -> str:
        return f"no PARAM_VALUE after {self.attempts} tries (unknown on this firmware?)"


class OptionalParamRead(ParamRead):
    """One try at a parameter only an optional add-on has (e.g. the companion watchdog
    script's STW_WD_MODE): ArduPilot does not answer an unknown name, so no answer is the
    ordinary outcome, logged quietly."""

    failure_log_level = logging.DEBUG

    def __init__(self, name: str, timeout_s: float):
        super().__init__(name, timeout_s, 0)


class ParamSet(ParamRead):
    """PARAM_SET, confirmed by a PARAM_VALUE carrying the new value."""

    def __init__(self, name: str, value: float, param_type: int, timeout_s: float, retries: int):
        super().__init__(name, timeout_s, retries)
        self.description = f"set {name} = {value:g}"
        self.wanted = float(value)
        self.param_type = param_type

    def _send(self, link) -> None:
        link.mav.param_set_send(
            link.target_system, link.target_component, self.name.encode("ascii"), self.wanted, self.param_type
        )

    def on_message(self, msg, now: float) -> None:
        Transaction.on_message(self, msg, now)
        if msg.get_type() == "PARAM_VALUE" and str(msg.param_id) == self.name and self.pending:
            self.value = float(msg.param_value)
            if math.isclose(self.value, self.wanted, rel_tol=1e-6, abs_tol=1e-6):
                self.done()
            else:
                self.fail(f"autopilot kept {self.value:g}")


def set_message_interval(msg_id: int, rate_hz: float, timeout_s: float, retries: int) -> CommandLong:
    """MAV_CMD_SET_MESSAGE_INTERVAL: param1 message id, param2 interval in us."""
    interval_us = round(1e6 / rate_hz)
    return CommandLong(
        MAV_CMD_SET_MESSAGE_INTERVAL,
        (float(msg_id), float(interval_us), 0.0),
        f"message {msg_id} at {rate_hz:g} Hz",
        timeout_s,
        retries,
    )


def takeoff(altitude_m: float, timeout_s: float, retries: int) -> CommandLong:
    """MAV_CMD_NAV_TAKEOFF in GUIDED: param7 altitude (m above home)."""
    return CommandLong(
        MAV_CMD_NAV_TAKEOFF,
        (0.0, 0.0, 0.0, math.nan, math.nan, math.nan, float(altitude_m)),
        f"take off to {altitude_m:g} m",
        timeout_s,
        retries,
    )


def run_blocking(vehicle, tx: TxT) -> TxT:
    """Drive ``tx`` to completion through ``vehicle.pump``; raise CommandFailed on failure."""
    vehicle.submit(tx)
    while tx.pending:
        vehicle.pump(0.05)
    if tx.status is TxStatus.FAILED:
        raise CommandFailed(tx.error or tx.description)
    return tx


__all__ = [
    "ArmDisarm",
    "CommandFailed",
    "CommandLong",
    "HeartbeatConfirmed",
    "LinkError",
    "ParamRead",
    "ParamSet",
    "SetMode",
    "Transaction",
    "TxStatus",
    "run_blocking",
    "set_message_interval",
    "takeoff",
]
