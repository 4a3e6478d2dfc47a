"""The results folder of a sweep: one file per finished cell, merged into Parquet and CSV.

Layout of ``DIR``::

    sweep.toml        the spec of the last run, as given
    manifest.json     the cells of that spec in order: key and input values
    cells/KEY.json    one finished cell: its row and its exact scenario text
    failed.json       cells whose last run failed, with the error (absent when none)
    results.parquet   one row per finished cell of the manifest, in manifest order
    results.csv       the same rows without the scenario text

A cell file is written to a temporary name and renamed, so it is either whole or absent: a
sweep stopped at any moment and started again skips the cells that have a file and runs the
others. ``KEY`` is a hash of the cell's inputs (scenario label and text, method, objective,
seed, budget), so a cell is never written under two names. Only one sweep may write a folder
at a time (a lock file, released when its process ends, however it ends).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import math
import os
from pathlib import Path

import pandas as pd

from suav_sitl.errors import UserError
from suav_sitl.sweep.cell import OUTCOME_COLUMNS
from suav_sitl.sweep.flying import FLOWN_COLUMNS
from suav_sitl.sweep.spec import KEY_LENGTH, Cell, SweepSpec

CELL_FORMAT = "suav-sitl.sweep-cell"
MANIFEST_FORMAT = "suav-sitl.sweep"
FORMAT_VERSION = 1
RESULTS = ("results.parquet", "results.csv")


def _atomic_write(path: Path, data: bytes, sync: bool = True) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as handle:
        handle.write(data)
        if sync:
            handle.flush()
            os.fsync(handle.fileno())
    os.replace(tmp, path)


def _is_key(name: str) -> bool:
    return len(name) == KEY_LENGTH and all(c in "0123456789abcdef" for c in name)


class ResultStore:
    """The folder ``out`` of one sweep (see the module docstring)."""

    def __init__(self, out: str | Path):
        self.out = Path(out)
        self.cells_dir = self.out / "cells"
        self._lock = None

    # -- locking -------------------------------------------------------------------------------

    @contextlib.contextmanager
    def locked(self):
        """Hold the folder's lock; :class:`UserError` when another sweep holds it."""
        self.cells_dir.mkdir(parents=True, exist_ok=True)
        handle = open(self.out / ".lock", "w")  # noqa: SIM115 - held for the whole block
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            raise UserError(f"{self.out}: another sweep is writing this folder") from None
        try:
            self._remove_temporaries()
            yield self
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()

    def _remove_temporaries(self) -> None:
        for folder in (self.out, self.cells_dir):
            for tmp in folder.glob(".*.tmp"):  # left by a process that was killed mid-write
                with contextlib.suppress(OSError):
                    tmp.unlink()

    # -- manifest ------------------------------------------------------------------------------

    def write_manifest(self, spec: SweepSpec, cells: list[Cell]) -> None:
        manifest = {
            "format": MANIFEST_FORMAT,
            "version": FORMAT_VERSION,
            "name": spec.name,
            "spec_source": spec.source,
            "columns": list(spec.input_columns),
            "axes": [axis.path for axis in spec.axes],
            "outcomes": list(outcome_columns(spec.fly is not None)),
            "cells": [{"key": cell.key, "inputs": cell.inputs} for cell in cells],
        }
        _atomic_write(self.out / "sweep.toml", spec.text.encode())
        _atomic_write(self.out / "manifest.json", json.dumps(manifest, indent=1).encode())

    def read_manifest(self) -> dict:
        path = self.out / "manifest.json"
        try:
            manifest = json.loads(path.read_text())
        except FileNotFoundError:
            raise UserError(f"{self.out}: not a sweep folder (no manifest.json)") from None
        except (OSError, ValueError) as error:
            raise UserError(f"{path}: cannot read: {error}") from None
        if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
            raise UserError(f"{path}: not a suav-sitl sweep manifest")
        version = manifest.get("version")
        if not isinstance(version, int) or isinstance(version, bool) or version > FORMAT_VERSION:
            raise UserError(
                f"{path}: sweep format version {version!r}; this suav-sitl reads versions up "
                f"to {FORMAT_VERSION}"
            )
        return manifest

    # -- cells ---------------------------------------------------------------------------------

    def cell_path(self, key: str) -> Path:
        return self.cells_dir / f"{key}.json"

    def write_cell(self, cell: Cell, outcome: dict) -> Path:
        """Write one finished cell atomically: its inputs, outcome and scenario text."""
        row = dict(cell.inputs)
        row.update({name: outcome[name] for name in outcome_columns("flown_time" in outcome)})
        if not math.isfinite(row["cost"]):
            row["cost"] = None  # JSON has no infinity; read back as inf
        record = {
            "format": CELL_FORMAT,
            "version": FORMAT_VERSION,
            "row": row,
            "scenario_text": cell.task.scenario_text,
        }
        path = self.cell_path(cell.key)
        _atomic_write(path, json.dumps(record, indent=1).encode())
        return path

    def read_cell(self, key: str) -> dict | None:
        """The row of a finished cell (with ``scenario_text``), or None when absent or bad."""
        try:
            record = json.loads(self.cell_path(key).read_text())
            row = dict(record["row"])
            row["scenario_text"] = record["scenario_text"]
        except (OSError, ValueError, KeyError, TypeError, RecursionError):
            return None
        if row.get("cell") != key or record.get("version") != FORMAT_VERSION:
            return None
        if not _valid_row(row):
            return None
        row["cost"] = math.inf if row["cost"] is None else float(row["cost"])
        return row

    def done_keys(self) -> set[str]:
        """Keys of the cells with a readable file (a bad file is removed, to be run again)."""
        done = set()
        for path in self.cells_dir.glob("*.json"):
            if not _is_key(path.stem):
                continue
            if self.read_cell(path.stem) is None:
                with contextlib.suppress(OSError):
                    path.unlink()
                continue
            done.add(path.stem)
        return done

    def write_failures(self, failures: dict[str, dict]) -> None:
        path = self.out / "failed.json"
        if failures:
            _atomic_write(path, json.dumps(failures, indent=1).encode())
        else:
            with contextlib.suppress(FileNotFoundError):
                path.unlink()

    # -- tables --------------------------------------------------------------------------------

    def table(self, with_text: bool = True) -> pd.DataFrame:
        """One row per finished cell of the manifest, in manifest order."""
        manifest = self.read_manifest()
        rows = []
        for entry in manifest["cells"]:
            row = self.read_cell(entry["key"])
            if row is not None:
                row.update(entry["inputs"])  # the manifest's inputs are the cell's (its key)
                rows.append(row)
        columns = list(manifest["columns"]) + manifest.get("outcomes", list(OUTCOME_COLUMNS))
        if with_text:
            columns.append("scenario_text")
        frame = pd.DataFrame(rows, columns=columns)
        frame["feasible"] = frame["feasible"].astype(bool)
        for name in ("flown_arrived", "flown_clear", "flown_feasible"):
            if name in frame:
                frame[name] = frame[name].astype(bool)
        for name in ("seed", "pop_size", "iterations", "nfev"):
            frame[name] = frame[name].astype("int64")
        return frame

    def merge(self) -> tuple[pd.DataFrame, list[Path]]:
        """Write ``results.parquet`` and ``results.csv`` from the cell files; return the table
        (with the scenario text) and the paths."""
        frame = self.table(with_text=True)
        parquet, csv = (self.out / name for name in RESULTS)
        tmp = parquet.with_name(f".{parquet.name}.{os.getpid()}.tmp")
        frame.to_parquet(tmp, engine="pyarrow", index=False)
        os.replace(tmp, parquet)
        text = frame.drop(columns=["scenario_text"]).to_csv(index=False)
        _atomic_write(csv, text.encode(), sync=False)
        return frame, [parquet, csv]


#: The type every checked column of a cell row must have (a number is an int or a float,
#: never a bool; ``cost`` may also be None, for an infinite cost).
_NUMBER_COLUMNS = (
    "flight_time",
    "energy_total",
    "energy_min",
    "shadow_time",
    "wall_time",
    "flown_time",
    "flown_energy_final",
    "flown_energy_min",
    "cross_track_max",
    "cross_track_rms",
)
_BOOL_COLUMNS = ("feasible", "flown_arrived", "flown_clear", "flown_feasible")
_INT_COLUMNS = ("seed", "pop_size", "iterations", "nfev")
_TEXT_COLUMNS = (
    "infeasible_reason",
    "cell",
    "scenario_sha256",
    "scenario_text",
    "scenario",
    "scenario_name",
    "method",
    "objective",
    "worker",
    "package_version",
    "finished_at",
)
#: The number columns that a planned cell always has finite (a NaN there is damage).
_FINITE_COLUMNS = ("flight_time", "energy_total", "energy_min", "shadow_time", "wall_time")


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _valid_row(row: dict) -> bool:
    """Whether a cell file's row has every outcome column of its kind with the right type, and
    the scenario text its hash names: a damaged or edited cell is planned again."""
    import hashlib

    flown = "flown_time" in row
    if any(name not in row for name in (*outcome_columns(flown), *_INT_COLUMNS)):
        return False
    if not all(isinstance(v, str | int | float | None) for v in row.values()):
        return False
    checks = (
        (_NUMBER_COLUMNS, _is_number),
        (_BOOL_COLUMNS, lambda v: isinstance(v, bool)),
        (_INT_COLUMNS, lambda v: isinstance(v, int) and not isinstance(v, bool)),
        (_TEXT_COLUMNS, lambda v: isinstance(v, str)),
    )
    for names, check in checks:
        if not all(check(row[name]) for name in names if name in row):
            return False
    if not all(math.isfinite(row[name]) for name in _FINITE_COLUMNS if name in row):
        return False
    cost = row["cost"]  # None: an infinite cost (a NaN is never written)
    if not (cost is None or (_is_number(cost) and math.isfinite(cost))):
        return False
    digest = hashlib.sha256(row["scenario_text"].encode()).hexdigest()
    return digest == row["scenario_sha256"]


def outcome_columns(flown: bool) -> tuple[str, ...]:
    """The outcome columns of a row: the planning ones, and the flight's when ``flown``."""
    return OUTCOME_COLUMNS + (FLOWN_COLUMNS if flown else ())


def read_results(out: str | Path) -> pd.DataFrame:
    """The results table of a sweep folder, read from its cell files (the ground truth)."""
    return ResultStore(out).table(with_text=True)
