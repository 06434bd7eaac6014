"""The preflight report of ``stwind-companion check``: items, statuses, text and JSON.

Each item PASSes or FAILs with a line saying how to fix it; INFO items only report.
"""

from __future__ import annotations

import json
import logging
import re
from dataclasses import asdict, dataclass, field

log = logging.getLogger(__name__)

PASS, FAIL, INFO = "PASS", "FAIL", "INFO"


@dataclass
class CheckItem:
    name: str
    status: str
    detail: str
    fix: str | None = None


@dataclass
class CheckReport:
    url: str
    items: list[CheckItem] = field(default_factory=list)

    def add(self, name: str, status: str, detail: str, fix: str | None = None) -> CheckItem:
        item = CheckItem(name, status, detail, fix)
        self.items.append(item)
        (log.warning if status == FAIL else log.debug)("check %s: %s %s", name, status, detail)
        return item

    def item(self, name: str) -> CheckItem | None:
        return next((i for i in self.items if i.name == name), None)

    @property
    def failures(self) -> list[CheckItem]:
        return [i for i in self.items if i.status == FAIL]

    @property
    def ok(self) -> bool:
        return not self.failures

    def text(self) -> str:
        lines = [f"stwind-companion check: {self.url}"]
        for i in self.items:
            lines.append(f"  {i.status:<4}  {i.name:<24} {i.detail}")
            if i.fix:
                lines.append(f"  {'':<4}  {'':<24} fix: {i.fix}")
        passed = sum(i.status == PASS for i in self.items)
        verdict = "ready to fly" if self.ok else "NOT ready to fly"
        lines.append(f"check: {passed} passed, {len(self.failures)} failed: {verdict}")
        return "\n".join(lines)

    def as_dict(self) -> dict:
        return {"url": self.url, "ok": self.ok, "items": [asdict(i) for i in self.items]}


def report_json(report: CheckReport) -> str:
    return json.dumps(report.as_dict(), indent=2)


def split_fix(message: str) -> tuple[str, str | None]:
    """The MAVLink layer's errors end in "fix: ..." (or "Fix: ..."): detail and fix apart."""
    match = re.search(r"[;.]?\s*\b[Ff]ix:\s*", message)
    if match is None:
        return message, None
    return message[: match.start()], message[match.end() :]
