"""Ctrl-C in Python stops a sweep that runs without the GIL: it raises Interrupted (a
KeyboardInterrupt) and the rows that finished stay readable from it."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest
import ngpc_testbed as nt

from conftest import SCENARIOS


def test_sigint_stops_a_sweep_and_keeps_the_finished_rows() -> None:
    grid = {"plant.coulomb_n": "0:0.5:400"}
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt) as e:
            nt.sweep(SCENARIOS / "coulomb-friction.toml", set=grid, plant="engine", threads=1)
    finally:
        timer.cancel()
    assert isinstance(e.value, nt.Interrupted)
    table = e.value.table
    assert table is not None
    # Some rows finished or stopped, not all 800 (400 variants x 2 controllers).
    assert 0 < len(table) < 800
    status = set(table.columns["status"])
    assert status <= {"ok", "interrupted"}, status


def test_the_gil_is_released_while_a_sweep_runs() -> None:
    ticks = []
    stop = threading.Event()

    def count() -> None:
        while not stop.is_set():
            ticks.append(time.monotonic())
            stop.wait(0.005)

    t = threading.Thread(target=count)
    t.start()
    try:
        start = time.monotonic()
        nt.sweep(SCENARIOS / "coulomb-friction.toml", set={"plant.coulomb_n": "0:0.4:8"},
                 plant="model", threads=1)
        end = time.monotonic()
    finally:
        stop.set()
        t.join()
    # A thread that needs the GIL kept running while the sweep did: a call that held the GIL
    # would leave no tick between its start and its end.
    inside = [x for x in ticks if start < x < end]
    assert len(inside) >= 3, (len(inside), end - start)
