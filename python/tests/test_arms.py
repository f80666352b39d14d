"""An arm scenario through the bindings: the runs' arrays are the command line's CSV (every
joint's every signal, exactly: the CSV writes shortest round-trip numbers and no negative zero,
so the values compare equal as numbers, NaN where the CSV cell is empty), and the summary is
the command line's JSON object per run."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import ngpc_testbed as nt

from conftest import ROOT, ngpc, read_csv

ARM = ROOT / "models" / "arms" / "two-link-friction.toml"


def test_arm_run_arrays_equal_the_cli_csv(tmp_path: pathlib.Path) -> None:
    csv_path, summary = tmp_path / "arm.csv", tmp_path / "arm.json"
    ngpc("run", str(ARM), "--plant", "engine", "--plant", "model", "--duration", "0.5",
         "--no-save", "--csv", str(csv_path), "--summary", str(summary), cwd=tmp_path)
    header, rows = read_csv(csv_path)
    names = ["time" if h == "t_s" else h.split("[", 1)[0] for h in header]
    runs = nt.run(ARM, plant=["engine", "model"], duration=0.5)
    assert len(runs) == 8
    for r in runs:
        mine = [row for row in rows if row[1] == r.controller and row[2] == r.plant]
        assert len(mine) == len(r.time), (r.plant, r.controller)
        for j, name in enumerate(names[3:], start=3):
            want = np.array([float(row[j]) if row[j] else np.nan for row in mine])
            got = r.signals[name]
            assert got.dtype == np.float64
            assert np.array_equal(got, want, equal_nan=True), (r.plant, r.controller, name)
        assert r.units["q_shoulder"] == "rad" and r.units["tau_elbow"] == "N·m"
    cli = json.loads(summary.read_text())
    assert [r.summary for r in runs] == cli


def test_set_on_an_arm_scenario_is_the_cli_set(tmp_path: pathlib.Path) -> None:
    summary = tmp_path / "set.json"
    ngpc("run", str(ARM), "--duration", "0.5", "--no-save", "--summary", str(summary),
         "--set", "controller[ngpc].horizon_s=0.25", "--set", "reference.elbow.amplitude=-0.2",
         cwd=tmp_path)
    runs = nt.run(ARM, duration=0.5,
                  set={"controller[ngpc].horizon_s": 0.25, "reference.elbow.amplitude": -0.2})
    assert [r.summary for r in runs] == json.loads(summary.read_text())
    plain = nt.run(ARM, duration=0.5)
    assert [r.summary for r in runs] != [r.summary for r in plain]


def test_a_wrong_set_on_an_arm_scenario_names_it() -> None:
    try:
        nt.run(ARM, set={"plant.frction": True})
    except nt.ScenarioError as e:
        assert "plant.frction" in str(e) and "friction" in str(e), str(e)
    else:
        raise AssertionError("a wrong key must be refused")


def test_an_arm_sweep_table_is_the_cli_sweep_csv(tmp_path: pathlib.Path) -> None:
    csv_path = tmp_path / "sweep.csv"
    ngpc("sweep", str(ARM), "--set", "controller.horizon_s=0.4,0.5", "--set",
         "timing.duration_s=0.5", "--csv", str(csv_path), cwd=tmp_path)
    header, rows = read_csv(csv_path)
    table = nt.sweep(ARM, set={"controller.horizon_s": "0.4,0.5", "timing.duration_s": 0.5},
                     threads=1)
    assert list(table.columns) == header
    # 2 variants x 4 controllers x 2 joints, the joint in `output`.
    assert len(table) == len(rows) == 16
    assert list(table.columns["output"][:2]) == ["shoulder", "elbow"]
    for j, name in enumerate(header):
        col = table.columns[name]
        cells = [row[j] for row in rows]
        if col.dtype == np.float64:
            want = np.array([float(c) if c else np.nan for c in cells])
            assert np.array_equal(col, want, equal_nan=True), name
        else:
            assert [str(x) for x in col] == cells, name
