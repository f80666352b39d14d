"""Sweeps spread over a Dask cluster: the sweep cut into shards (``ngpc sweep --shard K/N``),
one task each on a ``dask.distributed`` client, merged with ``ngpc sweep merge``'s proofs.

Install the optional extra (``pip install './python[dask]'``); Dask is imported only when this
module's :func:`sweep` is called::

    from dask.distributed import Client, LocalCluster
    from ngpc_testbed.dask import sweep

    with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
        table = sweep(client, "models/scenarios/coulomb-friction.toml",
                      set={"plant.coulomb_n": "0:0.5:400"})

The merged table equals ``ngpc_testbed.sweep`` of the same arguments on one machine, column for
column and bit for bit. A shard is a pure task of its arguments: a worker lost mid-shard has its
shard run again by Dask elsewhere, and the merge still proves it got every row of every variant
exactly once. Ctrl-C while the shards run cancels the ones not finished and raises
:class:`ngpc_testbed.Interrupted` with nothing merged. The workers read the scenario's files (its
URDF) at the same paths: one machine, or a shared file system.
"""

from __future__ import annotations

import uuid
from typing import Any, List, Mapping, Optional, Sequence, Union

from . import (
    Interrupted,
    Scenario,
    ScenarioLike,
    SetValue,
    ShardTable,
    Table,
    _scenario,
)
from . import merge as _merge
from . import sweep as _sweep

__all__ = ["sweep"]


def _shard(
    scenario: Scenario,
    set: Mapping[str, SetValue],
    monte_carlo: int,
    plant: List[str],
    shard: tuple,
    threads: int,
) -> ShardTable:
    """One shard, on a worker."""
    return _sweep(  # type: ignore[return-value]
        scenario, set=set, monte_carlo=monte_carlo, plant=plant, shard=shard, threads=threads
    )


def sweep(
    client: Any,
    scenario: ScenarioLike,
    *,
    set: Mapping[str, SetValue],
    monte_carlo: Optional[int] = None,
    plant: Union[None, str, Sequence[str]] = None,
    shards: Optional[int] = None,
    threads: int = 1,
) -> Table:
    """``ngpc_testbed.sweep`` as ``shards`` tasks on the Dask ``client`` (default: one per
    worker thread of its cluster), merged into the whole sweep's table. ``threads``: each
    task's threads (default 1, one core per worker thread; the rows do not depend on it)."""
    sc = Scenario(_scenario(scenario))
    plants = [plant] if isinstance(plant, str) else list(plant or [])
    n = shards if shards is not None else max(1, sum(client.nthreads().values()))
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"shards: a whole number >= 1, not {n!r}")
    run = uuid.uuid4().hex[:12]
    futures = [
        client.submit(
            _shard,
            sc,
            dict(set),
            monte_carlo or 0,
            plants,
            (k, n),
            threads,
            key=f"ngpc-sweep-{run}-{k}-of-{n}",
        )
        for k in range(1, n + 1)
    ]
    try:
        tables = client.gather(futures)
    except KeyboardInterrupt:
        finished = sum(1 for f in futures if f.status == "finished")
        client.cancel(futures, force=True)
        raise Interrupted(
            f"interrupted: {finished} of {n} shards had finished; the others were cancelled "
            "and nothing was merged"
        ) from None
    return _merge(tables)
