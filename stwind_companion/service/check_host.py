"""The host's items of ``stwind-companion check``: interpreter and libraries, the log
folder, the signing key file."""

from __future__ import annotations

import importlib.metadata
import re
import shutil
import sys
import tempfile
from pathlib import Path

from stwind_companion.mavlink import LinkError, load_signing_key
from stwind_companion.service.check_report import FAIL, INFO, PASS, CheckReport, split_fix

LIBRARIES = ("stwind-companion", "pymavlink", "numpy", "PyYAML", "fastcrc", "lxml", "matplotlib")


def environment(report: CheckReport) -> None:
    running = ".".join(map(str, sys.version_info[:3]))
    try:
        needed = importlib.metadata.metadata("stwind-companion")["Requires-Python"] or ""
    except importlib.metadata.PackageNotFoundError:
        needed = ""
    match = re.fullmatch(r"\s*>=\s*(\d+)\.(\d+)\s*", needed)
    where = f"Python {running} ({sys.executable})"
    if match is None:
        report.add("interpreter", INFO, f"{where}; package metadata not found (not installed with pip?)")
    elif sys.version_info[:2] >= (int(match[1]), int(match[2])):
        report.add("interpreter", PASS, f"{where}, needs {needed.strip()}")
    else:
        report.add(
            "interpreter",
            FAIL,
            f"{where}, needs {needed.strip()}",
            "install Python 3.11 (e.g. `uv python install 3.11`) and a venv with it (README)",
        )
    versions = []
    for name in LIBRARIES:
        try:
            versions.append(f"{name} {importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{name} not installed")
    report.add("libraries", INFO, ", ".join(versions))


def log_folder(report: CheckReport, config) -> None:
    folder = Path(config.logging.log_dir).expanduser().absolute()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".check-", delete=True) as probe:
            probe.write(b"stwind-companion check\n")
            probe.flush()
        free_gb = shutil.disk_usage(folder).free / 1e9
    except OSError as exc:
        report.add(
            "log folder",
            FAIL,
            f"{folder}: cannot write: {exc.strerror or exc}",
            f"create it for the service user (`sudo install -d -o stwind -g stwind {folder}`; the unit's "
            "LogsDirectory= makes /var/log/stwind-companion), or set logging.log_dir",
        )
        return
    report.add("log folder", PASS, f"{folder} writable, {free_gb:.1f} GB free")


def signing_key(report: CheckReport, config) -> bool:
    path = config.mavlink.signing_key_file
    if not path:
        report.add("signing key", INFO, "none (mavlink.signing_key_file is empty): unsigned link")
        return True
    try:
        load_signing_key(path)
    except LinkError as exc:
        text, fix = split_fix(str(exc))
        report.add(
            "signing key",
            FAIL,
            text,
            (fix + "; " if fix else "") + "the service user (stwind) must own "
            "it; it holds the 32-byte key, raw or as 64 hex digits",
        )
        return False
    report.add("signing key", PASS, f"{path}: 32-byte key, readable by its owner only")
    return True
