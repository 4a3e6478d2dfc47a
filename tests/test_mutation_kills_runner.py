"""The sweep runner's edges that mutation testing found untested (tools/results/mutation.md):
the summary a user reads after a sweep (at most five failed cells by name, then a count of
the rest; "run the same command again" only while cells are left), the progress bar that
``progress=True`` shows even off a terminal and that counts each finished cell once, and
the options after ``out`` being keyword-only."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_sweep_resume import N_CELLS, CountingEngine, _spec, folder  # noqa: F401 - a fixture

from suav_sitl.sweep import run_sweep
from suav_sitl.sweep.runner import SweepSummary


def _summary(total: int, skipped: int, ran: int, n_failed: int) -> SweepSummary:
    failed = {f"cell{n:02d}": f"error {n}" for n in range(n_failed)}
    return SweepSummary(out=Path("out"), total=total, skipped=skipped, ran=ran, failed=failed)


def test_seven_failures_name_five_and_count_the_other_two():
    text = _summary(total=10, skipped=1, ran=2, n_failed=7).lines()
    named = [line for line in text if line.startswith("  failed cell ")]
    assert named == [f"  failed cell cell{n:02d}: error {n}" for n in range(5)]
    assert "  ... and 2 more (see failed.json)" in text


@pytest.mark.parametrize("n_failed", [0, 3, 5])
def test_five_failures_or_fewer_are_all_named_and_nothing_more(n_failed):
    text = _summary(total=10, skipped=1, ran=2, n_failed=n_failed).lines()
    assert sum(line.startswith("  failed cell ") for line in text) == n_failed
    assert not any(line.startswith("  ...") for line in text)


def test_a_finished_sweep_does_not_ask_to_be_run_again():
    text = _summary(total=4, skipped=1, ran=3, n_failed=0).lines()
    assert text == ["sweep done: 4 of 4 cells finished (1 from before, 3 now), 0 failed"]


@pytest.mark.parametrize("ran", [0, 3])
def test_an_unfinished_sweep_asks_to_be_run_again(ran):
    text = _summary(total=5, skipped=1, ran=ran, n_failed=1).lines()
    assert text[-1] == "run the same command again to finish the remaining cells"


def test_progress_true_shows_a_bar_that_counts_each_cell_once(folder, tmp_path, capsys):  # noqa: F811
    summary = run_sweep(_spec(folder), tmp_path, engine=CountingEngine(), progress=True)
    assert summary.ran == N_CELLS
    bar = capsys.readouterr().err  # not a terminal: shown only because progress is True
    states = [part for part in bar.split("\r") if "cell" in part]
    assert states, "no progress bar was drawn"
    assert f"{N_CELLS}/{N_CELLS}" in states[-1]
    assert all(f"{n}/{N_CELLS}" not in bar for n in range(N_CELLS + 1, 2 * N_CELLS + 1))


def test_the_options_after_out_are_keyword_only(folder, tmp_path):  # noqa: F811
    spec = _spec(folder)
    summary = run_sweep(spec=spec, out=tmp_path, engine=CountingEngine(), progress=False)
    assert summary.done == N_CELLS
    with pytest.raises(TypeError):
        run_sweep(spec, tmp_path, None)  # type: ignore[misc] - workers only by name


def test_six_failures_name_five_and_count_the_sixth():
    text = _summary(total=10, skipped=1, ran=2, n_failed=6).lines()
    assert sum(line.startswith("  failed cell ") for line in text) == 5
    assert "  ... and 1 more (see failed.json)" in text


class ClosingEngine(CountingEngine):
    """A counting engine that remembers how often it was closed."""

    def __init__(self):
        super().__init__()
        self.closed = 0

    def close(self):
        self.closed += 1


def test_the_sweep_closes_the_engine_it_made_and_not_the_caller_s(folder, tmp_path, monkeypatch):  # noqa: F811
    made = ClosingEngine()
    monkeypatch.setattr("suav_sitl.sweep.runner.make_engine", lambda workers, scheduler: made)
    run_sweep(_spec(folder), tmp_path / "own", progress=False)
    assert made.closed == 1 and made.sent  # its own engine ran the cells, then was closed
    given = ClosingEngine()
    run_sweep(_spec(folder), tmp_path / "given", engine=given, progress=False)
    assert given.sent and given.closed == 0  # the caller's engine stays the caller's to close
