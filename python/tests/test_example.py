"""The shipped example runs without matplotlib (it prints its table and says why there is no
picture), and with it when it is installed."""

from __future__ import annotations

import pathlib
import runpy
import sys

import pytest

from conftest import ROOT

EXAMPLE = ROOT / "examples" / "engine_vs_model.py"


def test_the_example_runs_with_matplotlib_absent(tmp_path, capsys, monkeypatch) -> None:
    # None in sys.modules makes `import matplotlib` raise ImportError, installed or not.
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    out = tmp_path / "x.png"
    monkeypatch.setattr(sys, "argv", [str(EXAMPLE), str(out)])
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    said = capsys.readouterr().out
    assert "matplotlib is not installed" in said
    assert "engine  ngpc" in said and "model   pid-predictive" in said
    assert not out.exists()


def test_the_example_draws_its_picture_with_matplotlib(tmp_path, monkeypatch) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "x.png"
    monkeypatch.setattr(sys, "argv", [str(EXAMPLE), str(out)])
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
