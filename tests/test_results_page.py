"""A benchmark rewrites the top of its results page and keeps the hand-written rest."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))

from results_page import MARKER, write_page  # noqa: E402


def test_a_new_page_is_the_table_and_the_marker(tmp_path):
    page = tmp_path / "bench.md"
    write_page(page, ["# Bench", "", "| a | 1 |"])
    assert page.read_text() == f"# Bench\n\n| a | 1 |\n\n{MARKER}\n"
    write_page(page, ["# Bench", "", "| a | 2 |"])  # and the marker stays, once
    assert page.read_text() == f"# Bench\n\n| a | 2 |\n\n{MARKER}\n"


def test_a_page_without_the_marker_keeps_its_old_text_below(tmp_path):
    page = tmp_path / "bench.md"
    page.write_text("# Bench\n\n## Before and after\nmeasured by hand\n")
    write_page(page, ["# Bench", "| a | 2 |"])
    top, rest = page.read_text().split(MARKER)
    assert top == "# Bench\n| a | 2 |\n\n"
    assert "## Before and after\nmeasured by hand" in rest


def test_the_hand_written_part_survives_every_run(tmp_path):
    page = tmp_path / "bench.md"
    page.write_text(f"# Bench\n| a | 1 |\n\n{MARKER}\n\n## Findings\nkept\n")
    for value in (2, 3):
        write_page(page, ["# Bench", f"| a | {value} |"])
    text = page.read_text()
    assert text == f"# Bench\n| a | 3 |\n\n{MARKER}\n\n## Findings\nkept\n"
    assert text.count(MARKER) == 1


def _git(tree: Path, *arguments: str) -> str:
    import subprocess

    command = ["git", "-C", str(tree), "-c", "user.name=t", "-c", "user.email=t@t", *arguments]
    return subprocess.run(command, capture_output=True, text=True, check=True).stdout.strip()


def test_a_page_names_a_tree_by_its_commit_and_says_when_it_has_changes(tmp_path, monkeypatch):
    import shutil

    from results_page import commit_of

    # git looks no higher than tmp_path's parent, wherever the temporary folders are
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path.parent))
    assert commit_of(tmp_path) == "not a git checkout"
    if shutil.which("git") is None:
        return
    _git(tmp_path, "init", "-q")
    (tmp_path / "bench.py").write_text("x = 1\n")
    _git(tmp_path, "add", "bench.py")
    subject = "a subject long enough to be cut where the label would pass seventy characters"
    _git(tmp_path, "commit", "-q", "-m", subject)
    short_hash = _git(tmp_path, "log", "-1", "--format=%h")
    (tmp_path / "results.md").write_text("an untracked file is not a change to what runs\n")
    assert commit_of(tmp_path) == short_hash
    labelled = commit_of(tmp_path, subject=True)
    assert labelled == f"{short_hash} {subject}"[:67] + "..."
    (tmp_path / "bench.py").write_text("x = 2\n")
    assert commit_of(tmp_path) == f"{short_hash} with changes"
    assert commit_of(tmp_path, subject=True).startswith(f"{short_hash} with changes a subject")
