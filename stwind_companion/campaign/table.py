"""The results table: Parquet parts under ``DIR/runs/``, one per finished batch.

Each batch is written as soon as it arrives, to a temporary name then renamed, so a
crash or Ctrl-C leaves only whole parts; ``--resume`` reads the keys already there. The
schema is fixed (every parameter, metric and outcome column, nullable), so parts written
by different workers, sessions or machines concatenate into one table.
"""

from __future__ import annotations

import dataclasses
import os
import uuid
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from stwind_companion.campaign.simrun import EXTRA_FIELDS
from stwind_companion.campaign.spec import DIMENSIONS
from stwind_companion.simulation import RunMetrics

_PY_TYPES = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "choice": pa.string()}


def _metric_type(tp) -> pa.DataType:
    text = str(tp)
    if "bool" in text:
        return pa.bool_()
    if "int" in text and "float" not in text:
        return pa.int64()
    return pa.float64()


SCHEMA = pa.schema(
    [
        ("key", pa.string()),
        ("campaign", pa.string()),
        ("scenario", pa.string()),
        ("controller", pa.string()),
        ("config_id", pa.string()),
    ]
    + [(name, _PY_TYPES[d.kind]) for name, d in DIMENSIONS.items()]
    + [(f.name, _metric_type(f.type)) for f in dataclasses.fields(RunMetrics)]
    + [
        ("outcome", pa.string()),
        ("lost", pa.bool_()),
        ("false_alarm", pa.bool_()),
        ("missed_alarm", pa.bool_()),
        ("alarm_level_n", pa.float64()),
        ("peak_force_true_n", pa.float64()),
        ("thrust_chatter", pa.float64()),
        ("saturation_fraction", pa.float64()),
        ("sim_s", pa.float64()),
        ("wall_s", pa.float64()),
        ("error", pa.string()),
    ]
)
assert set(EXTRA_FIELDS) <= set(SCHEMA.names)

COMPARED = [n for n in SCHEMA.names if n != "wall_s"]
"""Columns that are the same wherever a run executes (wall time is not)."""


def runs_dir(out: Path) -> Path:
    return Path(out) / "runs"


def write_part(out: Path, rows: list[dict]) -> Path:
    """Write rows as one new part file, atomically."""
    folder = runs_dir(out)
    folder.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pylist([{n: row.get(n) for n in SCHEMA.names} for row in rows], schema=SCHEMA)
    name = f"part-{uuid.uuid4().hex}.parquet"
    tmp = folder / f".{name}.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, folder / name)
    return folder / name


def read_table(out: Path) -> pa.Table:
    """Every finished run under ``out``, sorted by key (empty table if none)."""
    parts = sorted(runs_dir(out).glob("part-*.parquet"))
    if not parts:
        return SCHEMA.empty_table()
    table = pa.concat_tables([pq.read_table(p, schema=SCHEMA) for p in parts])
    return table.sort_by("key")


def done_keys(out: Path) -> set[str]:
    return set(read_table(out).column("key").to_pylist())
