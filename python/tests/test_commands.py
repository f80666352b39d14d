"""gains, model, analyze and check mirror their commands: the same JSON as `--json`, the same
verdicts as `ngpc check`."""

from __future__ import annotations

import json
import pathlib
import shutil

import ngpc_testbed as nt

from conftest import ROOT, SCENARIOS, ngpc


def test_model_equals_ngpc_model_json(tmp_path: pathlib.Path) -> None:
    path = str(SCENARIOS / "formula-duffing.toml")
    cli = json.loads(ngpc("model", path, "--at", "x=0.01,v=0.2", "--json", cwd=tmp_path).stdout)
    assert nt.model(path, at={"x": 0.01, "v": 0.2}) == cli
    assert cli["rho"] == 2


def test_analyze_equals_ngpc_analyze_json(tmp_path: pathlib.Path) -> None:
    path = str(SCENARIOS / "default.toml")
    out = tmp_path / "a.json"
    ngpc("analyze", path, "--linear-only", "--json", str(out), cwd=tmp_path)
    cli = json.loads(out.read_text())
    mine = nt.analyze(path, linear_only=True)
    assert mine == cli
    assert mine["controllers"][0]["controller"] == "pid-predictive"


def test_check_holds_the_shipped_baselines_and_names_a_move(tmp_path: pathlib.Path) -> None:
    shipped = nt.check(baseline=ROOT / "models" / "baselines")
    assert shipped["ok"] is True
    assert len(shipped["baselines"]) == shipped["planned"] == len(
        list((ROOT / "models" / "baselines").glob("*.json"))
    )
    # Bless one into a new folder, move one of its metrics far outside its bound: check names
    # it, as `ngpc check` does (exit 1 there).
    base = tmp_path / "baselines"
    blessed = nt.check(SCENARIOS / "coulomb-friction.toml", baseline=base, bless=True)
    assert [pathlib.Path(p).name for p in blessed["blessed"]] == ["coulomb-friction.json"]
    f = base / "coulomb-friction.json"
    doc = json.loads(f.read_text())
    doc["runs"][0]["metrics"]["iae"] *= 2.0
    f.write_text(json.dumps(doc, indent=2))
    moved = nt.check(baseline=base)
    assert moved["ok"] is False
    metrics = [m["metric"] for m in moved["baselines"][0]["moved"]]
    assert metrics == ["iae"]
    p = ngpc("check", "--baseline", str(base), cwd=tmp_path, ok=False)
    assert p.returncode == 1 and "iae" in p.stdout + p.stderr
    shutil.rmtree(base)
