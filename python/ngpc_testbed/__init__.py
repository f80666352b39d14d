"""ngpc_testbed: nonlinear PID predictive control on a URDF slider in rapier, from Python.

The same library the ``ngpc`` command line runs, with the same numbers::

    import ngpc_testbed as nt
    runs = nt.run("models/scenarios/coulomb-friction.toml", plant=["engine", "model"])
    for r in runs:
        print(r.plant, r.controller, r.summary["settling_time_s"])
        x = r.signals["position"]          # numpy float64, one value per control tick
    table = nt.sweep("models/scenarios/coulomb-friction.toml",
                     set={"plant.coulomb_n": "0:0.5:11"})
    df = table.to_pandas()

Scenarios are a path, a :class:`Scenario` (``Scenario.from_toml(text)``,
``Scenario.from_dict(d)``) or a dict. A bad scenario raises :class:`ScenarioError` (a
``ValueError``) with the located message the command line prints; a run or an output that fails
raises :class:`RunError`. Ctrl-C stops a run or a sweep at its next tick and raises
:class:`Interrupted` (a ``KeyboardInterrupt``) holding what finished.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import RunError, ScenarioError

__all__ = [
    "Interrupted",
    "Run",
    "RunError",
    "Scenario",
    "ScenarioError",
    "ShardTable",
    "Table",
    "analyze",
    "check",
    "gains",
    "merge",
    "model",
    "run",
    "sweep",
]

__version__ = _native.__version__

PathLike = Union[str, "os.PathLike[str]"]
SetValue = Union[str, float, int, bool]


class Scenario:
    """A scenario, read and checked when it is made.

    Make one with :meth:`from_file`, :meth:`from_toml` or :meth:`from_dict`. A relative URDF path
    in a TOML text or a dict is resolved against ``base_dir`` (default: the current folder), as a
    file's is against the file's folder.
    """

    __slots__ = ("_native",)

    def __init__(self, native: "_native.Scenario") -> None:
        self._native = native

    @classmethod
    def from_file(cls, path: PathLike) -> "Scenario":
        """The scenario in the TOML file ``path``."""
        return cls(_native.Scenario.from_file(os.fspath(path)))

    @classmethod
    def from_toml(cls, text: str, *, base_dir: Optional[PathLike] = None) -> "Scenario":
        """The scenario written in ``text`` (a scenario file's contents)."""
        base = os.fspath(base_dir) if base_dir is not None else ""
        return cls(_native.Scenario.from_toml(text, base))

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], *, base_dir: Optional[PathLike] = None
    ) -> "Scenario":
        """The scenario whose tables are ``data`` (``{"plant": {"urdf": ...}, ...}``)."""
        base = os.fspath(base_dir) if base_dir is not None else ""
        return cls(_native.Scenario.from_json(json.dumps(data), base))

    @property
    def name(self) -> str:
        """The scenario's ``name``."""
        return self._native.name

    @property
    def plants(self) -> List[str]:
        """Every plant its model runs on (``engine`` and ``model``, or ``model`` alone)."""
        return list(self._native.plants)

    @property
    def controllers(self) -> List[str]:
        """Its controllers' labels, in order."""
        return list(self._native.controllers)

    def __repr__(self) -> str:
        return f"Scenario({self.name!r})"

    def __reduce__(self) -> Any:
        # Pickled as its text and path, and checked again where it is unpickled (another
        # process of a cluster reads the same URDF there: one machine or a shared file system).
        return (_scenario_from_parts, self._native.parts())


def _scenario_from_parts(text: str, path: str, file: bool) -> "Scenario":
    return Scenario(_native.Scenario.from_parts(text, path, file))


ScenarioLike = Union[PathLike, Scenario, Mapping[str, Any]]


def _scenario(s: ScenarioLike) -> "_native.Scenario":
    if isinstance(s, Scenario):
        return s._native
    if isinstance(s, Mapping):
        return Scenario.from_dict(s)._native
    if isinstance(s, (str, os.PathLike)):
        return Scenario.from_file(s)._native
    raise TypeError(
        f"scenario: a path, a Scenario or a dict, not {type(s).__name__}"
    )


def _names(value: Union[None, str, Sequence[str]], what: str) -> List[str]:
    if value is None:
        return []
    if isinstance(value, str):
        return [value]
    names = list(value)
    for v in names:
        if not isinstance(v, str):
            raise TypeError(f"{what}: names (str), not {type(v).__name__}")
    return names


def _settings(set: Optional[Mapping[str, SetValue]]) -> List[tuple]:
    """``{"plant.coulomb_n": 0.3}`` as the ``KEY=VALUE`` pairs ``--set`` takes."""
    if set is None:
        return []
    out = []
    for k, v in set.items():
        if isinstance(v, bool):
            v = "true" if v else "false"
        elif isinstance(v, float):
            v = repr(v)  # the shortest text that reads back as the same float
        out.append((str(k), str(v)))
    return out


class Run:
    """One finished run: a (plant, controller) pair of a scenario.

    ``signals`` maps each signal the run has, named as the run CSV's header names it without its
    unit (``time``, ``position``, ``disturbance_estimate``, ...), to a numpy float64 array with one
    value per control tick; ``units[name]`` is its unit. ``summary`` holds the keys of the command
    line's JSON summary.
    """

    __slots__ = ("plant", "controller", "summary", "signals", "units")

    def __init__(
        self,
        plant: str,
        controller: str,
        summary: Dict[str, Any],
        signals: Dict[str, np.ndarray],
        units: Dict[str, str],
    ) -> None:
        self.plant = plant
        self.controller = controller
        self.summary = summary
        self.signals = signals
        self.units = units

    @property
    def time(self) -> np.ndarray:
        """The time of each control tick, in s."""
        return self.signals["time"]

    def to_pandas(self) -> "Any":
        """The signals as a pandas DataFrame (one column per signal; needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.signals)

    def to_polars(self) -> "Any":
        """The signals as a polars DataFrame (needs polars)."""
        import polars as pl

        return pl.DataFrame(self.signals)

    def __repr__(self) -> str:
        return (
            f"Run(plant={self.plant!r}, controller={self.controller!r}, "
            f"status={self.summary.get('status')!r}, ticks={len(self.time)})"
        )


class Table:
    """A sweep's rows: ``columns`` maps each column of the command line's sweep CSV to a numpy
    array (float64 for numbers, with NaN for an empty cell; str for the rest)."""

    __slots__ = ("columns",)

    def __init__(self, columns: Dict[str, np.ndarray]) -> None:
        self.columns = columns

    def __len__(self) -> int:
        for v in self.columns.values():
            return len(v)
        return 0

    def __getitem__(self, column: str) -> np.ndarray:
        return self.columns[column]

    def to_pandas(self) -> "Any":
        """The rows as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.columns)

    def to_polars(self) -> "Any":
        """The rows as a polars DataFrame (needs polars)."""
        import polars as pl

        return pl.DataFrame(self.columns)

    def __repr__(self) -> str:
        return f"Table({len(self)} rows, columns={list(self.columns)})"


class ShardTable(Table):
    """One shard of a sweep (``sweep(..., shard=(k, n))``): its rows as a :class:`Table`, and
    ``csv``, the text ``ngpc sweep --shard K/N --csv`` writes (its shard line first), which
    :func:`merge` proves whole. It pickles (it travels between the processes of a cluster) and
    its ``to_pandas()`` works after the trip."""

    __slots__ = ("shard", "csv")

    def __init__(self, columns: Dict[str, np.ndarray], shard: tuple, csv: str) -> None:
        super().__init__(columns)
        self.shard = shard
        self.csv = csv

    def __reduce__(self) -> Any:
        return (ShardTable, (self.columns, self.shard, self.csv))

    def __repr__(self) -> str:
        k, n = self.shard
        return f"ShardTable({k}/{n}, {len(self)} rows, columns={list(self.columns)})"


class Interrupted(KeyboardInterrupt):
    """Ctrl-C stopped a run or a sweep. What finished before it is kept: ``table`` (a sweep's
    finished rows) or ``runs`` (a run's runs, each up to where it stopped)."""

    def __init__(self, message: str, *, table: Optional[Table] = None,
                 runs: Optional[List[Run]] = None) -> None:
        super().__init__(message)
        self.table = table
        self.runs = runs


def _table(raw: Dict[str, Any]) -> Table:
    cols: Dict[str, np.ndarray] = {}
    for name, values in raw.items():
        if isinstance(values, np.ndarray):
            cols[name] = values
        else:
            cols[name] = np.array(values, dtype=str)
    return Table(cols)


def _runs(raw: List[tuple]) -> List[Run]:
    return [
        Run(plant, controller, json.loads(summary), signals, units)
        for (plant, controller, summary, signals, units) in raw
    ]


def run(
    scenario: ScenarioLike,
    *,
    plant: Union[None, str, Sequence[str]] = None,
    controller: Union[None, str, Sequence[str]] = None,
    duration: Optional[float] = None,
    set: Optional[Mapping[str, SetValue]] = None,
    save: Optional[PathLike] = None,
    threads: Optional[int] = None,
) -> List[Run]:
    """Runs the scenario, as ``ngpc run`` does: one :class:`Run` per (plant, controller).

    ``plant``: ``"engine"``, ``"model"`` or a list (default: the engine, or the model plant for a
    model written as formulas without a slider). ``controller``: labels to run (default: all).
    ``duration``: overrides the scenario's, in s. ``set``: the sweep's dotted keys with one value
    each, ``{"plant.coulomb_n": 0.3}``, as ``--set``. ``save``: write a Rerun recording there.
    ``threads``: worker threads (default: one per core; the numbers do not depend on it).
    """
    sc = _scenario(scenario)
    try:
        raw = _native.run(
            sc,
            _names(plant, "plant"),
            _names(controller, "controller"),
            duration,
            _settings(set),
            os.fspath(save) if save is not None else None,
            threads or 0,
        )
    except _native.NativeInterrupt as e:
        message, raw_runs = e.args
        raise Interrupted(message, runs=_runs(raw_runs)) from None
    return _runs(raw)


def sweep(
    scenario: ScenarioLike,
    *,
    set: Mapping[str, SetValue],
    monte_carlo: Optional[int] = None,
    plant: Union[None, str, Sequence[str]] = None,
    threads: Optional[int] = None,
    shard: Optional[Tuple[int, int]] = None,
) -> Table:
    """A study, as ``ngpc sweep``: ``set`` maps dotted keys to specs (``"0:0.5:11"``, a list
    ``"a,b,c"``, one value, ``"~normal(mean,std)"``); ``monte_carlo`` runs per grid point. The
    sweep runs without the GIL; Ctrl-C raises :class:`Interrupted` whose ``table`` holds the rows
    that finished.

    ``shard=(k, n)``: only the k-th of n deterministic slices (``--shard k/n``), returned as a
    :class:`ShardTable` whose ``csv`` is the text the command line writes; :func:`merge` joins
    the n of them into this whole table (``ngpc_testbed.dask.sweep`` runs them on a cluster)."""
    sc = _scenario(scenario)
    if shard is not None:
        if (
            not isinstance(shard, tuple)
            or len(shard) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in shard)
        ):
            raise TypeError(f"shard: a tuple (k, n) of two ints, not {shard!r}")
    try:
        raw, text = _native.sweep(
            sc,
            _settings(set),
            monte_carlo or 0,
            _names(plant, "plant"),
            threads or 0,
            shard,
        )
    except _native.NativeInterrupt as e:
        message, raw_table = e.args
        raise Interrupted(message, table=_table(raw_table)) from None
    if shard is not None:
        return ShardTable(_table(raw).columns, shard, text)
    return _table(raw)


def merge(tables: Sequence["ShardTable"]) -> Table:
    """The shards of one sweep (``sweep(..., shard=(k, n))``, in any order) joined into the whole
    sweep's table, with ``ngpc sweep merge``'s proofs: a shard given twice, one missing, one of
    another sweep, or one cut short is refused (:class:`ScenarioError`, a ``ValueError``,
    naming it ``shards[i]`` by its place in the list), and nothing is returned."""
    tables = list(tables)
    for i, t in enumerate(tables):
        if not isinstance(t, ShardTable):
            raise TypeError(
                f"shards[{i}]: a ShardTable (sweep(..., shard=(k, n))), not {type(t).__name__}"
            )
    return _table(_native.merge([t.csv for t in tables]))


def gains(rho: int, order: int, horizon: float) -> Dict[str, Any]:
    """The exact gains of ``ngpc gains --rho RHO --order R --horizon T --json``."""
    return json.loads(_native.gains(rho, order, horizon))


def model(scenario: ScenarioLike, *, at: Optional[Mapping[str, float]] = None) -> Dict[str, Any]:
    """The design's Step 1 for the scenario's model, as ``ngpc model --json``: relative degrees,
    Lie derivatives and gains, at the state ``at`` (default: the scenario's start)."""
    pairs = [(str(k), float(v)) for k, v in (at or {}).items()]
    return json.loads(_native.model(_scenario(scenario), pairs))


def analyze(
    scenario: ScenarioLike,
    *,
    controller: Union[None, str, Sequence[str]] = None,
    plant: Union[None, str, Sequence[str]] = None,
    linear_only: bool = False,
    frequencies: Optional[str] = None,
    threads: Optional[int] = None,
) -> Dict[str, Any]:
    """Margins, poles and Bode data, as ``ngpc analyze --json``: linearised at rest, and (unless
    ``linear_only``) measured by stepped sines on each plant. ``frequencies``: ``"LO:HI:N"`` in
    rad/s (the command line's --frequencies)."""
    return json.loads(
        _native.analyze(
            _scenario(scenario),
            _names(controller, "controller"),
            _names(plant, "plant"),
            linear_only,
            frequencies,
            threads or 0,
        )
    )


def check(
    scenarios: Union[None, ScenarioLike, Sequence[PathLike]] = None,
    *,
    baseline: PathLike,
    bless: bool = False,
) -> Dict[str, Any]:
    """The regression check ``ngpc check``: each baseline in the folder ``baseline`` (or those of
    ``scenarios``, paths), with ``ok`` and what moved. ``bless`` writes them instead."""
    if scenarios is None:
        paths: List[str] = []
    elif isinstance(scenarios, (str, os.PathLike)):
        paths = [os.fspath(scenarios)]
    else:
        paths = [os.fspath(p) for p in scenarios]  # type: ignore[arg-type]
    return json.loads(_native.check(paths, os.fspath(baseline), bless))
