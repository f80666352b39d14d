"""A sweep on Dask (issue 33): 400 variants as shard tasks on a LocalCluster of two worker
processes, one worker killed mid-run, merged equal to the single-machine sweep bit for bit in
every column; Ctrl-C while the shards run cancels them and merges nothing. Skipped where the
optional extra (``pip install './python[dask]'``) is not installed; CI installs it."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest
import ngpc_testbed as nt

from conftest import SCENARIOS, same_table

distributed = pytest.importorskip("distributed")

from ngpc_testbed.dask import sweep as dask_sweep  # noqa: E402

SCENARIO = SCENARIOS / "default.toml"
GRID = {"plant.coulomb_n": "0:0.4:400", "timing.duration_s": "3"}


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
        silence_logs=40,
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_a_400_variant_sweep_on_two_workers_one_killed_equals_the_whole(client) -> None:
    whole = nt.sweep(SCENARIO, set=GRID)
    assert len(whole) == 400
    workers = client.run(os.getpid)  # {address: pid}
    assert len(workers) == 2
    victim, pid = next(iter(workers.items()))
    killed = {}

    def kill_busy() -> None:
        # Once the victim has a shard in hand (and has run it a while), its process is killed:
        # the shard is lost mid-run, and Dask runs it again on the restarted worker.
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if client.processing().get(victim):
                time.sleep(0.1)
                killed["busy"] = bool(client.processing().get(victim))
                os.kill(pid, signal.SIGKILL)
                killed["at"] = time.monotonic()
                return
            time.sleep(0.005)

    killer = threading.Thread(target=kill_busy)
    killer.start()
    merged = dask_sweep(client, SCENARIO, set=GRID, shards=8)
    returned = time.monotonic()
    killer.join()
    assert killed.get("busy"), "the worker was killed while it held a shard"
    assert killed["at"] < returned, "and before the sweep's shards were all in"
    same_table(merged, whole)
    # The killed worker is gone: the nanny started another process in its place.
    assert pid not in client.run(os.getpid).values()


def test_ctrl_c_cancels_the_shards_and_merges_nothing(client) -> None:
    grid = {"plant.coulomb_n": "0:0.4:400", "timing.duration_s": "10"}
    timer = threading.Timer(1.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(nt.Interrupted) as e:
            dask_sweep(client, SCENARIO, set=grid, shards=16)
    finally:
        timer.cancel()
    assert "cancelled" in str(e.value) and "nothing was merged" in str(e.value)
    assert e.value.table is None
    # Nothing of it is left running on the cluster.
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(client.processing().values()):
        time.sleep(0.1)
    assert not any(client.processing().values())
