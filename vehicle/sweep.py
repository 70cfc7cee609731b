"""Sweeps that scale: run a list of configurations on the local cores or on a Dask cluster.

``run_sweep`` splits the configurations into chunks; each chunk is one compiled batch (which
already uses every local core through ``numba.prange``). Without a scheduler the chunks run
here, one after the other, with a progress bar; with ``scheduler`` (a ``dask.distributed``
address such as ``"tcp://10.0.0.5:8786"`` or a ``Client``) they are submitted to the
cluster and gathered as they finish. The result is the same either way.
"""

from __future__ import annotations

import numpy as np

from .model import Configs, Plant, simulate

__all__ = ["concat_configs", "run_sweep"]


def concat_configs(*configs: Configs) -> Configs:
    """One batch from several (field by field)."""
    return Configs(*(np.concatenate([np.atleast_1d(np.asarray(f, float)) for f in fields]) for fields in zip(*configs)))


def _take(configs: Configs, sl) -> Configs:
    return Configs(*(np.ascontiguousarray(f[sl]) for f in configs))


def _chunk_run(plant, configs, reference, dt, snapshot_step):
    res = simulate(plant, configs, reference, dt=dt, snapshot_step=snapshot_step)
    return res.energy, res.final, res.snapshot


def run_sweep(plant: Plant, configs: Configs, reference, dt: float = 0.1, snapshot_step: int = -1, scheduler=None,
              chunk: int = 1024, progress: bool = True, label: str = "sweep") -> dict:  # fmt: skip
    """Run every configuration on ``reference`` (1-D, m/s at ``dt``); returns
    ``{"energy": {...}, "final": {...}, "snapshot": {...}}`` of arrays over the configurations."""
    n = len(configs.mass)
    slices = [slice(i, min(i + chunk, n)) for i in range(0, n, chunk)]
    parts = [None] * len(slices)
    if scheduler is None:
        bar = _progress(progress, label, len(slices))
        for k, sl in enumerate(slices):
            parts[k] = _chunk_run(plant, _take(configs, sl), reference, dt, snapshot_step)
            bar.advance()
        bar.close()
    else:
        from distributed import Client, as_completed

        client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
        try:
            plant_f = client.scatter(plant, broadcast=True)
            ref_f = client.scatter(np.asarray(reference, float), broadcast=True)
            futures = {client.submit(_chunk_run, plant_f, _take(configs, sl), ref_f, dt, snapshot_step, pure=False): k
                       for k, sl in enumerate(slices)}  # fmt: skip
            bar = _progress(progress, label, len(slices))
            for fut in as_completed(futures):
                parts[futures[fut]] = fut.result()
                bar.advance()
            bar.close()
        finally:
            if not isinstance(scheduler, Client):
                client.close()
    return {key: {name: np.concatenate([p[i][name] for p in parts]) for name in parts[0][i]} if parts[0][i] else {}
            for i, key in enumerate(("energy", "final", "snapshot"))}  # fmt: skip


class _progress:
    """A rich progress bar over chunks (silent when disabled)."""

    def __init__(self, enabled, label, total):
        self._p = None
        if enabled and total > 1:
            from rich.progress import Progress

            self._p = Progress(transient=True)
            self._p.start()
            self._task = self._p.add_task(label, total=total)

    def advance(self):
        if self._p is not None:
            self._p.advance(self._task)

    def close(self):
        if self._p is not None:
            self._p.stop()
