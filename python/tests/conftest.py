"""Shared helpers: the repository's root, the `ngpc` binary the bindings are held against (the
one `cargo build --release` makes in the workspace's target directory, or $NGPC_BIN), and the
run CSV and sweep CSV read back as the command line wrote them."""

from __future__ import annotations

import csv
import os
import pathlib
import subprocess
from typing import Dict, List, Tuple

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "models" / "scenarios"


def ngpc_bin() -> pathlib.Path:
    given = os.environ.get("NGPC_BIN")
    path = pathlib.Path(given) if given else ROOT / "target" / "release" / "ngpc"
    if not path.is_file():
        pytest.fail(f"no ngpc binary at {path}: run `cargo build --release` (or set NGPC_BIN)")
    return path


def ngpc(*args: str, cwd: pathlib.Path, ok: bool = True) -> subprocess.CompletedProcess:
    """Runs the command line; with ``ok``, fails the test on a non-zero exit."""
    p = subprocess.run(
        [str(ngpc_bin()), *args], cwd=cwd, capture_output=True, text=True, check=False
    )
    if ok and p.returncode != 0:
        pytest.fail(f"ngpc {' '.join(args)} exited {p.returncode}:\n{p.stderr}")
    return p


def read_csv(path: pathlib.Path) -> Tuple[List[str], List[List[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def run_csv_columns(path: pathlib.Path) -> Dict[Tuple[str, str], Dict[str, np.ndarray]]:
    """The run CSV as {(plant, controller): {heading without unit: float64 array}}; a run's
    empty cells (a signal it does not have) are left out."""
    header, rows = read_csv(path)
    names = [h.split("[", 1)[0] for h in header]
    out: Dict[Tuple[str, str], Dict[str, List[float]]] = {}
    for row in rows:
        cells = dict(zip(names, row))
        run = out.setdefault((cells["plant"], cells["controller"]), {})
        for name, cell in zip(names, row):
            if name in ("plant", "controller", "scenario") or cell == "":
                continue
            run.setdefault(name, []).append(float(cell))
    return {k: {n: np.array(v, dtype=np.float64) for n, v in r.items()} for k, r in out.items()}


def bits(a: np.ndarray) -> np.ndarray:
    """The float64 values' bit patterns (equal bits: equal numbers, NaN and -0.0 included)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def same_table(a, b) -> None:
    """Two tables (``ngpc_testbed.Table``) with every column equal, floats bit for bit (NaN for
    NaN), the rest value for value."""
    assert list(a.columns) == list(b.columns)
    for name in a.columns:
        x, y = a[name], b[name]
        if x.dtype.kind == "f":
            assert np.array_equal(bits(x), bits(y)), name
        else:
            assert list(x) == list(y), name
