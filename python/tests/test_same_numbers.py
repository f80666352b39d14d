"""The bindings give the command line's numbers bit for bit: a run's arrays against the run CSV
`ngpc run --csv` writes, a sweep's columns against `ngpc sweep --csv`, a `set=` against an
edited copy of the scenario, a dict against its file."""

from __future__ import annotations

import math
import pathlib
import tomllib

import numpy as np
import ngpc_testbed as nt

from conftest import SCENARIOS, bits, ngpc, read_csv, run_csv_columns

FRICTION = SCENARIOS / "coulomb-friction.toml"


def test_run_arrays_equal_the_cli_csv_bit_for_bit(tmp_path: pathlib.Path) -> None:
    csv_path = tmp_path / "runs.csv"
    ngpc("run", str(FRICTION), "--plant", "engine", "--plant", "model", "--duration", "1.5",
         "--no-save", "--csv", str(csv_path), cwd=tmp_path)
    cli = run_csv_columns(csv_path)
    runs = nt.run(FRICTION, plant=["engine", "model"], duration=1.5)
    assert {(r.plant, r.controller) for r in runs} == set(cli)
    assert len(runs) == 4
    for r in runs:
        want = cli[(r.plant, r.controller)]
        assert set(r.signals) == set(want), (r.plant, r.controller)
        for name, values in r.signals.items():
            assert values.dtype == np.float64
            assert np.array_equal(bits(values), bits(want[name])), (r.plant, r.controller, name)
        assert r.units["time"] == "s" and r.units["position"] == "m"
        assert r.time is r.signals["time"]
        assert r.summary["plant"] == r.plant and r.summary["status"] == "ok"
        assert math.isclose(r.time[-1], 1.5, abs_tol=1e-3)


def test_the_summary_has_the_cli_json_keys_and_values(tmp_path: pathlib.Path) -> None:
    summary = tmp_path / "s.json"
    ngpc("run", str(FRICTION), "--duration", "1", "--no-save", "--summary", str(summary),
         cwd=tmp_path)
    import json

    cli = json.loads(summary.read_text())
    runs = nt.run(FRICTION, duration=1.0)
    assert [r.summary.keys() for r in runs] == [c.keys() for c in cli]
    for r, c in zip(runs, cli):
        r.summary.pop("wall_time_s"), c.pop("wall_time_s")
        assert r.summary == c


def test_a_sweep_table_equals_the_cli_sweep_csv(tmp_path: pathlib.Path) -> None:
    csv_path = tmp_path / "sweep.csv"
    ngpc("sweep", str(FRICTION), "--set", "plant.coulomb_n=0:0.4:3", "--set",
         "timing.duration_s=1", "--plant", "model", "--csv", str(csv_path), cwd=tmp_path)
    header, rows = read_csv(csv_path)
    table = nt.sweep(FRICTION, set={"plant.coulomb_n": "0:0.4:3", "timing.duration_s": 1},
                     plant="model", threads=1)
    assert list(table.columns) == header
    assert len(table) == len(rows) == 6
    for j, name in enumerate(header):
        col = table.columns[name]
        cells = [row[j] for row in rows]
        if col.dtype == np.int64:
            assert list(col) == [int(c) for c in cells], name
        elif col.dtype == np.float64:
            want = np.array([float(c) if c else math.nan for c in cells])
            assert np.array_equal(bits(col), bits(want)), name
        else:
            assert list(col) == cells, name


def test_set_equals_an_edited_copy_and_a_dict_equals_its_file(tmp_path: pathlib.Path) -> None:
    text = FRICTION.read_text()
    edited = tmp_path / "coulomb-friction.toml"
    edited.write_text(
        text.replace("coulomb_n = 0.2", "coulomb_n = 0.3").replace(
            'urdf = "../', f'urdf = "{(SCENARIOS.parent).as_posix()}/'
        )
    )
    by_set = nt.run(FRICTION, plant="model", duration=1.0, set={"plant.coulomb_n": 0.3})
    by_copy = nt.run(edited, plant="model", duration=1.0)
    data = tomllib.loads(edited.read_text())
    by_dict = nt.run(data, plant="model", duration=1.0)
    for a, b, c in zip(by_set, by_copy, by_dict):
        for name in a.signals:
            assert np.array_equal(bits(a.signals[name]), bits(b.signals[name])), name
            assert np.array_equal(bits(c.signals[name]), bits(b.signals[name])), name
    assert by_set[0].summary["final_output"] != nt.run(FRICTION, plant="model",
                                                        duration=1.0)[0].summary["final_output"]


def test_gains_equal_the_cli_and_the_closed_form(tmp_path: pathlib.Path) -> None:
    import json

    cli = json.loads(ngpc("gains", "--rho", "2", "--order", "0", "--horizon", "0.5", "--json",
                          cwd=tmp_path).stdout)
    g = nt.gains(2, 0, 0.5)
    assert g == cli
    # rho = 2, r = 0 (the paper's eq. 14 at r = 0): k0 = 10/(3 T^2), k1 = 5/(2 T).
    k = g["k"]
    assert math.isclose(k[0], 10.0 / (3.0 * 0.25), rel_tol=1e-15)
    assert math.isclose(k[1], 5.0 / (2.0 * 0.5), rel_tol=1e-15)


def test_save_writes_the_recording_the_cli_writes(tmp_path: pathlib.Path) -> None:
    mine = tmp_path / "mine.rrd"
    runs = nt.run(FRICTION, plant="model", duration=0.5, save=mine)
    cli = tmp_path / "cli.rrd"
    ngpc("run", str(FRICTION), "--plant", "model", "--duration", "0.5", "--save", str(cli),
         cwd=tmp_path)
    assert len(runs) == 2
    # An .rrd file (Rerun's magic), as large as the command line's to within its header's
    # timestamps.
    assert mine.read_bytes()[:4] == cli.read_bytes()[:4] == b"RRF2"
    assert abs(mine.stat().st_size - cli.stat().st_size) < 1024
    assert not list(tmp_path.glob("*.partial"))


def test_pid_predictive_on_a_formula_model_equals_the_cli_bit_for_bit(tmp_path: pathlib.Path) -> None:
    """pid-predictive (eq. 41) on the maglev written as formulas: a dict scenario through the
    bindings gives the run CSV the command line writes for the same file."""
    data = tomllib.loads((SCENARIOS / "maglev.toml").read_text())
    data["controller"][0]["kind"] = "pid-predictive"
    path = tmp_path / "maglev.toml"
    text = (SCENARIOS / "maglev.toml").read_text().replace(
        'kind = "ngpc-integral"', 'kind = "pid-predictive"'
    )
    path.write_text(text)
    csv_path = tmp_path / "runs.csv"
    ngpc("run", str(path), "--no-save", "--csv", str(csv_path), cwd=tmp_path)
    cli = run_csv_columns(csv_path)
    runs = nt.run(data, plant="model")
    assert [(r.plant, r.controller) for r in runs] == [("model", "pid-predictive")]
    r = runs[0]
    assert r.summary["status"] == "ok"
    for name, values in r.signals.items():
        assert np.array_equal(bits(values), bits(cli[(r.plant, r.controller)][name])), name
