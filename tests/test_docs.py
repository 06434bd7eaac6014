"""Every citation of a design document in the repository resolves.

Code, config and Markdown cite the design notes as ``docs/<file>.md#<anchor>`` (the
anchor GitHub makes from a heading), so a reader can follow the why of a line to its
section. A renamed heading or a deleted file would leave such a citation dangling
without any other test noticing: this scans every ``*.py``, ``*.md`` and ``*.yaml`` file
of the repository (not ``.git``, build artefacts or ``tests/data``) and fails naming the
file, line and citation that has no such document or no heading with that anchor.
The same scan fails on any pointer to a document outside the repository.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs"
SUFFIXES = {".py", ".md", ".yaml", ".toml", ".lua", ".service", ".sh"}
SKIP_DIRS = {".git", "build", "dist", "__pycache__", ".pytest_cache", ".hypothesis", ".eggs", "out", "stwind-demo"}
SKIP_PATHS = {REPO / "tests" / "data"}
CITATION = re.compile(r"docs/([A-Za-z0-9_.-]+)\.md#([A-Za-z0-9_-]+)")
HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
FENCE = re.compile(r"^ {0,3}(```|~~~)")
KNOWN_CITATIONS = {
    ("method", "engagement"),
    ("method", "latency"),
    ("method", "tilt-limit"),
    ("arducopter", "guided-timeout"),
}
"""Citations the code is known to make: the scan must find them (it is not vacuous)."""
OUTSIDE_POINTER = re.compile(r"SP[E]C|issue [0-9]|reference[ ]notes|\(reference[ ][0-9]|reference[ ]section[ ][0-9]")
"""Pointers to documents that are not in the repository (a specification, an issue
tracker, notes): each must be replaced by what it means or by a docs/ citation. The
character classes keep this line from matching itself."""


def github_anchor(heading: str) -> str:
    """GitHub's heading anchor: inline markup dropped, lowercase, punctuation removed
    (letters, digits, '_', '-' and spaces kept), spaces to '-'."""
    text = re.sub(r"`([^`]*)`", r"\1", heading)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = text.lower()
    text = "".join(ch for ch in text if ch.isalnum() or ch in "_- ")
    return text.replace(" ", "-")


def anchors(markdown: str) -> set[str]:
    """Anchors of every heading outside fenced code; repeats get GitHub's -1, -2 ..."""
    seen: dict[str, int] = {}
    out: set[str] = set()
    in_fence = False
    for line in markdown.splitlines():
        if FENCE.match(line):
            in_fence = not in_fence
            continue
        m = None if in_fence else HEADING.match(line)
        if m is None:
            continue
        base = github_anchor(m.group(2))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def _scanned_files():
    for root, dirs, files in os.walk(REPO):
        here = Path(root)
        dirs[:] = sorted(
            d for d in dirs if d not in SKIP_DIRS and not d.endswith(".egg-info") and here / d not in SKIP_PATHS
        )
        for name in sorted(files):
            if Path(name).suffix in SUFFIXES:
                yield here / name


def _citations():
    """(file, line number, document name, anchor) of every citation in the repository."""
    for path in _scanned_files():
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for lineno, line in enumerate(text.splitlines(), 1):
            for m in CITATION.finditer(line):
                yield path.relative_to(REPO), lineno, m.group(1), m.group(2)


def test_github_anchor_rules():
    assert github_anchor("Frames and units") == "frames-and-units"
    assert github_anchor("LAND and the land detector") == "land-and-the-land-detector"
    assert github_anchor("SET_ATTITUDE_TARGET") == "set_attitude_target"
    assert github_anchor("Tilt limit (eq. 35, 50)") == "tilt-limit-eq-35-50"
    assert github_anchor("The `Join` reference") == "the-join-reference"
    assert anchors("# A\n## A\n```\n## B\n```\n## C ##\n") == {"a", "a-1", "c"}


def test_every_docs_citation_resolves():
    found = list(_citations())
    assert KNOWN_CITATIONS <= {(doc, anchor) for _, _, doc, anchor in found}
    cache: dict[str, set[str] | None] = {}
    broken = []
    for rel, lineno, doc, anchor in found:
        if doc not in cache:
            target = DOCS / f"{doc}.md"
            cache[doc] = anchors(target.read_text(encoding="utf-8")) if target.is_file() else None
        heads = cache[doc]
        if heads is None:
            broken.append(f"{rel}:{lineno}: docs/{doc}.md#{anchor}: no file docs/{doc}.md")
        elif anchor not in heads:
            broken.append(f"{rel}:{lineno}: docs/{doc}.md#{anchor}: no heading with that anchor in docs/{doc}.md")
    assert not broken, "\n".join(broken)


@pytest.mark.parametrize(
    "doc, headings",
    [
        (
            "method",
            [
                "Frames and units",
                "Plant",
                "Altitude law",
                "Horizontal law",
                "Observer",
                "Tilt limit",
                "Thrust mapping",
                "Baselines",
                "Engagement",
                "Latency",
                "Wind alarm",
                "Scenarios and metrics",
            ],
        ),
        (
            "arducopter",
            [
                "SET_ATTITUDE_TARGET",
                "Guided timeout",
                "Modes and mode changes",
                "Arming and take-off",
                "LAND and the land detector",
                "Telemetry and streams",
                "Parameters",
                "Signing",
                "Attitude and position controllers",
                "SITL physics and wind",
            ],
        ),
        ("architecture", ["Packages", "Data flow", "Tests", "Extension points"]),
    ],
)
def test_design_documents_have_their_sections(doc, headings):
    """The sections other documents and the code may cite are there, as level-2 headings."""
    text = (DOCS / f"{doc}.md").read_text(encoding="utf-8")
    level2 = {m.group(2) for m in map(HEADING.match, text.splitlines()) if m and m.group(1) == "##"}
    assert [h for h in headings if h not in level2] == []


def test_relative_links_between_documents_resolve():
    """Links like ``[x](method.md#tilt-limit)`` inside docs/ point at a file and heading."""
    broken = []
    for path in sorted(DOCS.glob("*.md")):
        for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for m in re.finditer(r"\]\(([A-Za-z0-9_.-]+\.md)(?:#([A-Za-z0-9_-]+))?\)", line):
                target = DOCS / m.group(1)
                if not target.is_file():
                    broken.append(f"docs/{path.name}:{lineno}: {m.group(1)} does not exist")
                elif m.group(2) and m.group(2) not in anchors(target.read_text(encoding="utf-8")):
                    broken.append(f"docs/{path.name}:{lineno}: {m.group(1)}#{m.group(2)} has no such heading")
    assert not broken, "\n".join(broken)


def test_no_pointer_outside_the_repository():
    """The repository stands on its own: no line cites a document it does not hold."""
    outside = "see " + "S" + "PEC 4.2"  # spelt in two pieces so this line is not itself a finding
    assert OUTSIDE_POINTER.search(outside) and not OUTSIDE_POINTER.search("docs/method.md#observer")
    found = []
    for path in _scanned_files():
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for lineno, line in enumerate(text.splitlines(), 1):
            if OUTSIDE_POINTER.search(line):
                found.append(f"{path.relative_to(REPO)}:{lineno}: {line.strip()}")
    assert not found, f"{len(found)} lines cite documents outside the repository:\n" + "\n".join(found)
