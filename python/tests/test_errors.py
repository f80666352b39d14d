"""Errors cross into Python as the command line reports them: a bad scenario is a ScenarioError
(a ValueError) with the CLI's located message, a failed run a RunError; nothing panics."""

from __future__ import annotations

import pathlib
import tomllib

import pytest
import ngpc_testbed as nt

from conftest import SCENARIOS, ngpc

DEFAULT = SCENARIOS / "default.toml"


def cli_error(tmp_path: pathlib.Path, *args: str) -> str:
    p = ngpc(*args, cwd=tmp_path, ok=False)
    assert p.returncode == 2, p.stderr
    return p.stderr.strip().removeprefix("error: ")


def test_a_bad_key_in_a_file_is_a_scenario_error_with_the_cli_message(tmp_path) -> None:
    bad = tmp_path / "bad.toml"
    text = DEFAULT.read_text().replace('urdf = "../', f'urdf = "{SCENARIOS.parent.as_posix()}/')
    bad.write_text(text.replace("coulomb_n = 0.2", "coulomb_nn = 0.2"))
    with pytest.raises(nt.ScenarioError) as e:
        nt.run(bad)
    assert isinstance(e.value, ValueError)
    said = str(e.value)
    assert "coulomb_nn" in said and "bad.toml" in said
    assert said == cli_error(tmp_path, "run", str(bad), "--no-save")


def test_a_bad_value_in_a_dict_names_the_key(tmp_path) -> None:
    data = tomllib.loads(DEFAULT.read_text())
    data["plant"]["urdf"] = str(SCENARIOS.parent / "slider.urdf")
    data["timing"]["step_s"] = -1.0
    with pytest.raises(nt.ScenarioError, match="step_s"):
        nt.Scenario.from_dict(data)
    with pytest.raises(nt.ScenarioError, match="line"):
        nt.Scenario.from_toml("[plant]\nurdf = 3\n")


def test_a_bad_set_key_is_a_scenario_error_like_the_cli(tmp_path) -> None:
    with pytest.raises(nt.ScenarioError, match="plant.coulomb") as e:
        nt.run(DEFAULT, set={"plant.coulomb": 0.1})
    assert str(e.value) == cli_error(tmp_path, "run", str(DEFAULT), "--no-save", "--set",
                                     "plant.coulomb=0.1")


def test_wrong_arguments_are_value_or_type_errors_not_crashes() -> None:
    with pytest.raises(nt.ScenarioError, match="plant"):
        nt.run(DEFAULT, plant="moon")
    with pytest.raises(nt.ScenarioError, match="controller"):
        nt.run(DEFAULT, controller="nope")
    with pytest.raises(TypeError):
        nt.run(42)  # type: ignore[arg-type]
    with pytest.raises(nt.ScenarioError):
        nt.gains(0, 1, 1.0)
    with pytest.raises(nt.ScenarioError, match="missing.toml"):
        nt.run("missing.toml")


def test_a_diverging_run_is_a_run_error_with_the_cli_reason(tmp_path) -> None:
    text = (
        "[plant]\n"
        f'urdf = "{(SCENARIOS.parent / "slider.urdf").as_posix()}"\n'
        'construction = "joint-locked"\ninitial_position_m = 0.3\n'
        "f3_n_m3 = 1e9\ncoulomb_n = 0.0\n\n"
        "[model]\nmass_kg = 1.0\ndamping_ns_m = 5.0\nf1_n_m = 100.0\nf3_n_m3 = 0.0\n"
        "kt_n_per_u = 1.0\n\n"
        '[[controller]]\nkind = "ngpc"\n\n'
        '[reference]\nkind = "step"\namplitude_m = 0.01\n\n'
        "[timing]\nstep_s = 0.01\ncontrol_period_s = 0.01\nduration_s = 0.5\ncheck_step = false\n"
    )
    path = tmp_path / "diverge.toml"
    path.write_text(text)
    p = ngpc("run", str(path), "--plant", "engine", "--no-save", cwd=tmp_path, ok=False)
    assert p.returncode == 1, p.stderr
    with pytest.raises(nt.RunError) as e:
        nt.run(path, plant="engine")
    assert not isinstance(e.value, ValueError)
    assert "diverged" in str(e.value)
    # The reason is the command line's, word for word.
    assert str(e.value) in p.stderr
