"""Results pages that a benchmark rewrites in part: the top is its own, the rest is kept.

A page in ``tools/results/`` holds the table the benchmark writes on every run and, below a
marker line (always written, so that a page has a place for them), the sections written by
hand (before-and-after comparisons, findings). A run replaces what is above the marker and
keeps what is below. A page without the marker keeps all of its old text below the new
table, so a run never loses what was written.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

MARKER = (
    "<!-- The benchmark rewrites the page above this line on every run; "
    "what is below it is written by hand and kept. -->"
)


def write_page(path: Path, lines: list[str]) -> None:
    """Write the benchmark's ``lines`` at the top of the page ``path``, keeping the rest."""
    kept = ""
    if path.exists():
        old = path.read_text(encoding="utf-8")
        kept = old.split(MARKER, 1)[1] if MARKER in old else "\n\n" + old
    path.parent.mkdir(parents=True, exist_ok=True)
    top = "\n".join(lines).rstrip("\n")
    path.write_text(f"{top}\n\n{MARKER}{kept.rstrip()}\n", encoding="utf-8")


def commit_of(tree: Path, subject: bool = False) -> str:
    """The short hash of ``tree``'s checked-out commit, with its subject (cut to 70
    characters) if ``subject``: how a page names the trees it measured. A tree whose
    tracked files differ from that commit is named ``<hash> with changes``: what was
    measured is not the commit."""
    log = ["log", "-1", "--format=%h %s" if subject else "--format=%h"]
    line = _git(tree, *log) or "not a git checkout"
    if line != "not a git checkout" and _git(tree, "status", "--porcelain", "--untracked-files=no"):
        short_hash, _, rest = line.partition(" ")
        line = f"{short_hash} with changes" + (f" {rest}" if rest else "")
    return line if len(line) <= 70 else line[:67] + "..."


def _git(tree: Path, *arguments: str) -> str:
    """What ``git -C tree arguments`` prints, stripped; "" if it fails or git is missing."""
    try:
        result = subprocess.run(
            ["git", "-C", str(tree), *arguments], capture_output=True, text=True, check=False
        )
    except OSError:  # no git on this machine
        return ""
    return result.stdout.strip() if result.returncode == 0 else ""
