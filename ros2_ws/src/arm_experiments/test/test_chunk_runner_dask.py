"""The Dask executor gives the local executor's sweep results bit for bit (2-worker
LocalCluster on 127.0.0.1); run_chunks keeps the order, raises chunk errors, checks its fields,
and imports Dask only when asked to."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from typing import Any

import numpy as np
import pytest
from arm_experiments.chunk_runner import ExecutorError, run_chunks
from arm_experiments.episode import EpisodeConfig, PlantOptions
from arm_experiments.sweep import BatchResult, SweepGrid, run_sweep
from arm_model import ArmModel


def _assert_same(a: BatchResult, b: BatchResult) -> None:
    for field in dataclasses.fields(BatchResult):
        if field.name == "wall_time":      # measured, differs run to run
            continue
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, np.ndarray) and x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), field.name
        elif isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y), field.name
        else:
            assert x == y, field.name


def test_dask_sweep_equals_local() -> None:
    """Uneven chunks (7 rows, the last shorter) with measurement noise, delay and saturation:
    every chunk draws its own noise from the seed, on whichever worker runs it."""
    model = ArmModel.from_preset("lai2011_table1")
    x0 = SweepGrid(("q1", "q3"), (5, 4)).states()
    x0[0, :3] = [0.05, -0.05, 0.03]          # near upright: the LQR catch
    plant = PlantOptions(torque_limits=(30.0, 40.0), noise_velocity=0.01, seed=3,
                         delay_steps=1)
    config = EpisodeConfig(duration=1.0)
    args: dict[str, Any] = {"model": model, "controller": "lai2011", "params": {},
                            "limits": (30.0, 40.0), "plant": plant, "x0": x0,
                            "config": config, "chunk": 7, "progress": False}
    local = run_sweep(**args)
    dask = run_sweep(**args, executor="dask", workers=2)
    _assert_same(local, dask)
    # a real outcome, not only equal: the near-upright start is caught, the grid is not
    assert local.balanced[0] and local.balanced.sum() < 10
    assert local.balanced.size == 20


def test_dask_run_chunks_raises_the_chunk_error() -> None:
    # (the order of results is checked by the sweep above: 3 chunks, compared row by row)
    with pytest.raises(ValueError, match="math domain error"):
        run_chunks(math.sqrt, [1.0, -1.0, 4.0], "dask", workers=2, progress=False)


def test_local_run_chunks_and_validation() -> None:
    assert run_chunks(abs, [-3, 2, -1], progress=False) == [3, 2, 1]
    for kwargs, field in [({"executor": "ray"}, "executor"),
                          ({"executor": "dask", "scheduler": "http://host:8786"}, "scheduler"),
                          ({"executor": "dask", "scheduler": "tcp://host:99999"}, "scheduler"),
                          ({"executor": "local", "scheduler": "tcp://host:8786"}, "scheduler"),
                          ({"executor": "dask", "workers": 0}, "workers")]:
        with pytest.raises(ExecutorError, match=field):
            run_chunks(abs, [1], progress=False, **kwargs)  # type: ignore[arg-type]


def test_local_executor_does_not_import_dask() -> None:
    code = ("import sys; from arm_experiments.chunk_runner import run_chunks; "
            "assert run_chunks(abs, [-1], progress=False) == [1]; "
            "from arm_experiments import sweep; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip() == "[]"
