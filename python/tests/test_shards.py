"""Shards from Python (issue 33): ``sweep(..., shard=(k, n))`` returns the table and the CSV
text ``ngpc sweep --shard k/n --csv`` writes; ``merge`` joins shards into the whole sweep with
the command line's proofs and messages; a shard table survives pickling, ``to_pandas()``
included."""

from __future__ import annotations

import pathlib
import pickle

import pytest
import ngpc_testbed as nt

from conftest import SCENARIOS, ngpc, same_table

GRID = {"plant.coulomb_n": "0:0.5:7", "timing.duration_s": "0.5"}
SET_ARGS = ["--set", "plant.coulomb_n=0:0.5:7", "--set", "timing.duration_s=0.5"]
SCENARIO = SCENARIOS / "coulomb-friction.toml"


def test_a_shard_is_the_command_line_s_slice_byte_for_byte(tmp_path: pathlib.Path) -> None:
    for k in (1, 2, 3):
        t = nt.sweep(SCENARIO, set=GRID, plant="model", shard=(k, 3))
        assert isinstance(t, nt.ShardTable) and t.shard == (k, 3)
        ngpc("sweep", str(SCENARIO), *SET_ARGS, "--plant", "model", "--shard", f"{k}/3",
             "--csv", f"p{k}.csv", cwd=tmp_path)
        assert t.csv == (tmp_path / f"p{k}.csv").read_text()
        assert t.csv.startswith(f"# ngpc sweep shard {k}/3:")
        # Its rows are the CSV's rows (variants k-1, k-1+3, ...).
        assert sorted(set(int(v) % 3 for v in t["variant"])) == [k - 1]


def test_merged_shards_equal_the_whole_sweep_in_any_order() -> None:
    whole = nt.sweep(SCENARIO, set=GRID, plant=["engine", "model"])
    shards = [nt.sweep(SCENARIO, set=GRID, plant=["engine", "model"], shard=(k, 3))
              for k in (3, 1, 2)]
    same_table(nt.merge(shards), whole)


def test_merge_refuses_as_the_command_line_does(tmp_path: pathlib.Path) -> None:
    shards = [nt.sweep(SCENARIO, set=GRID, plant="model", shard=(k, 3)) for k in (1, 2, 3)]
    other = nt.sweep(SCENARIO, set={**GRID, "timing.duration_s": "0.4"}, plant="model",
                     shard=(3, 3))
    cut = nt.ShardTable(shards[2].columns, (3, 3), shards[2].csv[: len(shards[2].csv) // 2])
    cases = {
        "duplicate": [shards[0], shards[1], shards[1], shards[2]],
        "missing": [shards[0], shards[2]],
        "foreign": [shards[0], shards[1], other],
        "cut": [shards[0], shards[1], cut],
    }
    for what, given in cases.items():
        with pytest.raises(nt.ScenarioError) as e:
            nt.merge(given)
        # The command line's message for the same files named as Python names them.
        d = tmp_path / what
        d.mkdir()
        names = []
        for i, t in enumerate(given):
            (d / f"shards[{i}]").write_text(t.csv)
            names.append(f"shards[{i}]")
        p = ngpc("sweep", "merge", *names, "--csv", "out.csv", cwd=d, ok=False)
        assert p.returncode == 2, p.stderr
        cli = p.stderr.strip().removeprefix("error: ")
        assert str(e.value) == cli, what
        assert not (d / "out.csv").exists()
    with pytest.raises(TypeError, match="shards\\[0\\]: a ShardTable"):
        nt.merge([nt.sweep(SCENARIO, set=GRID, plant="model")])
    with pytest.raises(TypeError, match="a tuple \\(k, n\\)"):
        nt.sweep(SCENARIO, set=GRID, plant="model", shard=[1, 2])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="1 <= K <= N"):
        nt.sweep(SCENARIO, set=GRID, plant="model", shard=(4, 3))


def test_a_shard_table_and_a_scenario_survive_pickling() -> None:
    t = nt.sweep(SCENARIO, set=GRID, plant="model", shard=(2, 3))
    back = pickle.loads(pickle.dumps(t))
    assert isinstance(back, nt.ShardTable) and back.shard == (2, 3) and back.csv == t.csv
    same_table(back, t)
    sc = nt.Scenario.from_file(SCENARIO)
    sc2 = pickle.loads(pickle.dumps(sc))
    assert sc2.name == sc.name and sc2.controllers == sc.controllers
    text = nt.Scenario.from_toml(SCENARIO.read_text(), base_dir=SCENARIO.parent)
    same_table(
        nt.sweep(pickle.loads(pickle.dumps(text)), set=GRID, plant="model"),
        nt.sweep(text, set=GRID, plant="model"),
    )
    pd = pytest.importorskip("pandas")
    df = back.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == len(t)
    assert list(df.columns) == list(t.columns)
