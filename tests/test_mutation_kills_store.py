"""The sweep store's edges that mutation testing found untested (tools/results/mutation.md):
a sweep may write a folder that does not exist yet, files in ``cells/`` that are not cell
files are neither counted nor removed, a manifest of another kind is refused, and a table
with no rows yet has the column types of a full one."""

from __future__ import annotations

import pytest
from test_sweep_resume import CountingEngine, _spec, folder  # noqa: F401 - folder is a fixture

from suav_sitl.errors import UserError
from suav_sitl.sweep import ResultStore, read_results, run_sweep
from suav_sitl.sweep.spec import KEY_LENGTH


def test_a_new_folder_is_made_with_its_parents(tmp_path):
    out = tmp_path / "campaign" / "june"
    with ResultStore(out).locked() as store:
        assert store.cells_dir.is_dir()
        assert store.done_keys() == set()


def test_files_that_are_not_cells_are_left_alone(tmp_path):
    store = ResultStore(tmp_path)
    with store.locked():
        strangers = ["abc.json", "z" * KEY_LENGTH + ".json", "0" * (KEY_LENGTH + 1) + ".json"]
        for name in strangers:
            (store.cells_dir / name).write_text("{}")
        assert store.done_keys() == set()
        assert sorted(p.name for p in store.cells_dir.iterdir()) == sorted(strangers)


@pytest.mark.parametrize("text", ['{"format": "another-tool"}', "[1, 2]"])
def test_a_manifest_of_another_kind_is_refused(tmp_path, text):
    (tmp_path / "manifest.json").write_text(text)
    with pytest.raises(UserError, match="not a suav-sitl sweep manifest"):
        ResultStore(tmp_path).read_manifest()


def test_a_sweep_stopped_before_its_first_cell_has_an_empty_typed_table(folder, tmp_path):  # noqa: F811
    with pytest.raises(KeyboardInterrupt):
        run_sweep(_spec(folder), tmp_path, engine=CountingEngine(stop_after=0), progress=False)
    table = read_results(tmp_path)
    assert len(table) == 0
    for name in ("seed", "pop_size", "iterations", "nfev"):
        assert table[name].dtype == "int64", name
    assert table["feasible"].dtype == bool


def test_temporaries_left_by_a_killed_writer_are_removed(tmp_path):
    store = ResultStore(tmp_path)
    store.cells_dir.mkdir()
    stale = [
        tmp_path / ".results.csv.4242.tmp",
        store.cells_dir / f".{'a' * KEY_LENGTH}.json.4242.tmp",
    ]
    for path in stale:
        path.write_text("half a file")
    with store.locked():
        assert not any(path.exists() for path in stale)


def test_the_csv_has_the_columns_of_the_table_less_the_scenario_text(folder, tmp_path):  # noqa: F811
    run_sweep(_spec(folder), tmp_path, engine=CountingEngine(), progress=False)
    table = read_results(tmp_path)
    header = (tmp_path / "results.csv").read_text().splitlines()[0].split(",")
    assert header == [name for name in table.columns if name != "scenario_text"]


@pytest.mark.parametrize("version", [2, "1", None])
def test_a_manifest_of_another_format_version_is_refused(tmp_path, version):
    import json

    from suav_sitl.sweep.store import MANIFEST_FORMAT

    manifest = {"format": MANIFEST_FORMAT, "cells": []}
    if version is not None:
        manifest["version"] = version
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(UserError, match="sweep format version .*reads versions up to 1"):
        ResultStore(tmp_path).read_manifest()


def test_a_cell_file_of_another_format_version_is_rerun(folder, tmp_path):  # noqa: F811
    import json

    run_sweep(_spec(folder), tmp_path, engine=CountingEngine(), progress=False)
    store = ResultStore(tmp_path)
    key = sorted(store.done_keys())[0]
    record = json.loads(store.cell_path(key).read_text())
    record["version"] = 2
    store.cell_path(key).write_text(json.dumps(record))
    engine = CountingEngine()
    run_sweep(_spec(folder), tmp_path, engine=engine, progress=False)
    assert engine.sent == [[key]]


def _damage_one_cell(folder, tmp_path, change) -> str:  # noqa: F811
    """Run the sweep, then edit one finished cell's row with ``change(row)``; its key."""
    import json

    run_sweep(_spec(folder), tmp_path, engine=CountingEngine(), progress=False)
    store = ResultStore(tmp_path)
    key = sorted(store.done_keys())[0]
    record = json.loads(store.cell_path(key).read_text())
    change(record["row"])
    store.cell_path(key).write_text(json.dumps(record))
    return key


def _set(name, value):
    def change(row):
        row[name] = value

    return change


def _drop(name):
    def change(row):
        del row[name]

    return change


@pytest.mark.parametrize(
    "change",
    [
        _drop("energy_min"),  # an outcome column missing
        _drop("nfev"),  # an integer column missing
        _set("energy_min", [1.0]),  # not a number, nor any scalar
        _set("energy_min", "12.5"),  # a number column holding text
        _set("energy_min", float("nan")),  # a column a planned cell always has finite
        _set("seed", 1.5),  # an integer column holding a float ...
        _set("seed", True),  # ... or a bool
        _set("feasible", 1),  # a bool column holding a number
        _set("method", 3),  # a text column holding a number
        _set("cost", "12.5"),  # a cost that is not a number ...
        _set("cost", float("nan")),  # ... or not finite (None stands for an infinite one)
    ],
    ids=[
        "missing outcome",
        "missing int",
        "list",
        "text number",
        "nan",
        "float seed",
        "bool seed",
        "int flag",
        "number text",
        "text cost",
        "nan cost",
    ],
)
def test_a_damaged_cell_file_is_planned_again(folder, tmp_path, change):  # noqa: F811
    key = _damage_one_cell(folder, tmp_path, change)
    store = ResultStore(tmp_path)
    assert store.read_cell(key) is None
    engine = CountingEngine()
    run_sweep(_spec(folder), tmp_path, engine=engine, progress=False)
    assert engine.sent == [[key]]  # that cell alone, planned again


def test_every_good_cell_is_found_among_stray_and_bad_files(folder, tmp_path):  # noqa: F811
    """One file that is not a cell, or one bad cell file, does not end the scan."""
    run_sweep(_spec(folder), tmp_path, engine=CountingEngine(), progress=False)
    store = ResultStore(tmp_path)
    good = store.done_keys()
    assert len(good) >= 4
    for n in range(6):  # among the good ones in the folder's order, whatever it is
        (store.cells_dir / f"notes{n}.json").write_text("{}")
        (store.cells_dir / f"{n:0{KEY_LENGTH}x}.json").write_text("half a file")
    assert store.done_keys() == good


@pytest.mark.parametrize("text", ["{not json", None])
def test_an_unreadable_manifest_is_one_user_error(tmp_path, text):
    path = tmp_path / "manifest.json"
    if text is None:
        path.mkdir()  # reading it raises an OSError
    else:
        path.write_text(text)  # reading it raises a ValueError
    with pytest.raises(UserError, match="manifest.json: cannot read"):
        ResultStore(tmp_path).read_manifest()


def test_the_table_has_the_scenario_text_unless_asked_not_to(folder, tmp_path):  # noqa: F811
    run_sweep(_spec(folder), tmp_path, engine=CountingEngine(), progress=False)
    store = ResultStore(tmp_path)
    assert "scenario_text" in store.table().columns
    assert "scenario_text" not in store.table(with_text=False).columns


def test_a_flying_sweep_stopped_before_its_first_cell_has_typed_flown_flags(folder, tmp_path):  # noqa: F811
    import json

    from suav_sitl.sweep.store import FLOWN_COLUMNS, outcome_columns

    with pytest.raises(KeyboardInterrupt):
        run_sweep(_spec(folder), tmp_path, engine=CountingEngine(stop_after=0), progress=False)
    manifest_path = tmp_path / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["outcomes"] = list(outcome_columns(True))  # as a sweep with [fly] writes it
    manifest_path.write_text(json.dumps(manifest))
    table = read_results(tmp_path)
    assert len(table) == 0
    for name in ("flown_arrived", "flown_clear", "flown_feasible"):
        assert name in FLOWN_COLUMNS
        assert table[name].dtype == bool, name


def test_the_parquet_file_holds_the_table_s_columns_and_no_index(folder, tmp_path):  # noqa: F811
    """Other readers (pyarrow, DuckDB, polars) see the columns alone: no index column."""
    import pyarrow.parquet as pq

    run_sweep(_spec(folder), tmp_path, engine=CountingEngine(), progress=False)
    columns = pq.read_table(tmp_path / "results.parquet").column_names
    assert columns == list(read_results(tmp_path).columns)


def test_every_file_but_the_csv_is_on_disk_before_it_replaces_the_old(
    folder,  # noqa: F811
    tmp_path,
    monkeypatch,
):
    """A cell, the manifest and the spec are fsync'ed before their rename, so that a crash
    of the machine cannot leave a cell file that names a result it never held; the CSV,
    rewritten from the table at every merge, is not."""
    import builtins
    import os

    from suav_sitl.sweep import store as store_module

    opened, synced = {}, []
    real_open, real_fsync = builtins.open, os.fsync

    def tracking_open(path, mode="r", *args, **kwargs):
        handle = real_open(path, mode, *args, **kwargs)
        opened[handle.fileno()] = os.path.basename(path)
        return handle

    def spying_fsync(fd):
        synced.append(opened[fd][1:].rsplit(".", 2)[0])  # ".name.pid.tmp" -> "name"
        real_fsync(fd)

    monkeypatch.setattr(store_module, "open", tracking_open, raising=False)
    monkeypatch.setattr(store_module.os, "fsync", spying_fsync)
    run_sweep(_spec(folder), tmp_path, engine=CountingEngine(), progress=False)
    cells = {f"{key}.json" for key in ResultStore(tmp_path).done_keys()}
    assert cells and cells <= set(synced)
    assert {"manifest.json", "sweep.toml"} <= set(synced)
    assert "results.csv" not in synced and (tmp_path / "results.csv").exists()
