"""Which code trained which run: `provenance.csv` beside the shipped policies, one row per training run.

A row names the run (its policy file's stem), the code that trained it (the checkout's git commit, or the
installed package's version where there is no checkout), how that code summed the networks' forward passes
and which BLAS kernel CMA-ES ran on. The report groups the evaluated runs by it (hexdrake.report.studies), so
that a cell whose runs come from different code says so.
"""

from __future__ import annotations

import csv
import io
import subprocess
from importlib import metadata
from pathlib import Path

from hexdrake.common.blas import PINNED_CORETYPE, blas_kernel_pinned
from hexdrake.common.files import atomic_write_text, read_bounded

COLUMNS: tuple[str, ...] = ("run", "code", "networks", "cma_es_blas")
#: How this code sums the networks (Eq. 2.22-2.24): hexdrake.control.network_kernels' fixed order.
NETWORKS = "fixed-order loops"
MAX_BYTES = 1_000_000


#: What decides a training's numbers: the package and the files it reads its defaults from.
CODE_PATHS: tuple[str, ...] = ("hexdrake", "pyproject.toml")


def code_version(checkout: Path | None = None) -> str:
    """The checkout's commit that last changed the code (`git log -1 -- hexdrake pyproject.toml`, "+changes" when
    the working tree differs from it), else the package's installed version. A commit that only adds trained
    policies or results leaves the code as it was, so runs trained on either side of it name one commit.
    `checkout`: the git work tree to ask (default: the one this module sits in)."""
    if checkout is None:
        checkout = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "-C", str(checkout), "log", "-1", "--format=%h", "HEAD", "--", *CODE_PATHS],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(checkout), "status", "--porcelain", "--", *CODE_PATHS],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        try:
            return f"hexdrake {metadata.version('hexdrake')}"
        except metadata.PackageNotFoundError:
            return "unknown"
    return commit + ("+changes" if dirty else "")


def this_code() -> dict[str, str]:
    """The row fields (all but `run`) of a training this process runs."""
    return {
        "code": code_version(),
        "networks": NETWORKS,
        "cma_es_blas": f"OpenBLAS {PINNED_CORETYPE}" if blas_kernel_pinned() else "the machine's OpenBLAS kernel",
    }


def read_provenance(path: Path) -> dict[str, dict[str, str]]:
    """run -> its row ({} where there is no file); ValueError naming the file for one that is not provenance."""
    if not path.is_file():
        return {}
    reader = csv.DictReader(io.StringIO(read_bounded(path, "provenance", MAX_BYTES).decode("utf-8", "replace")))
    if tuple(reader.fieldnames or ()) != COLUMNS:
        raise ValueError(f"{path}: not a provenance.csv (its header must be {','.join(COLUMNS)})")
    return {row["run"]: row for row in reader}


def record_provenance(path: Path, run: str, fields: dict[str, str]) -> None:
    """Sets `run`'s row of `path` to `fields` (written atomically, rows sorted by run)."""
    rows = read_provenance(path)
    rows[run] = {"run": run, **{k: fields[k] for k in COLUMNS[1:]}}
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(COLUMNS), lineterminator="\n")
    writer.writeheader()
    for name in sorted(rows):
        writer.writerow(rows[name])
    atomic_write_text(path, buffer.getvalue())
