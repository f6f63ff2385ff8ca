"""Where an experiment's conditions run: a pool of local processes (the default), or Ray tasks on a
cluster that already runs (``--ray ADDRESS``) or on a local Ray started for the sweep (``--ray auto``;
``ray`` is the optional extra ``dslam[cluster]``). Both take a function and its jobs and yield the
results in the jobs' order, with one progress bar; what runs, the cache and the tables do not depend on
which. A Ray cluster's nodes need dslam installed and the runs folder at the same path (a shared
filesystem): the cache and the results live there ([docs/experiments.md](../docs/experiments.md))."""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

log = logging.getLogger(__name__)
HERE = Path(__file__).resolve().parent


class PoolExecutor:
    """``workers`` local processes (default: one per job, at most the cores)."""

    def __init__(self, workers: int | None = None):
        self.workers = workers

    def map(self, fn: Callable, jobs: list) -> Iterator:
        n = self.workers or min(len(jobs), os.cpu_count() or 1)
        with ProcessPoolExecutor(max_workers=max(1, n)) as pool:
            yield from pool.map(fn, jobs)


class RayExecutor:
    """Each job a Ray task of one CPU. ``address``: ``auto`` starts a local Ray of ``workers`` CPUs (all
    the cores by default) unless ``RAY_ADDRESS`` names a cluster; else the cluster at that address."""

    def __init__(self, address: str, workers: int | None = None):
        self.address, self.workers, self.ray = address, workers, None

    def _start(self):
        """Ray, initialised at the first sweep that runs anything (a ``--cached`` table starts none)."""
        if self.ray is not None:
            return self.ray
        try:
            import ray
        except ImportError:
            raise SystemExit("--ray needs Ray: pip install 'dslam[cluster]'") from None
        # the scripts' modules travel to the workers with the task (experiments/ is no package)
        env = {"working_dir": str(HERE), "excludes": ["results/", "__pycache__/"],
               "env_vars": {"OPENBLAS_NUM_THREADS": "1"}}
        if not ray.is_initialized():
            if self.address == "auto" and not os.environ.get("RAY_ADDRESS"):  # a Ray of its own
                ray.init(address="local", num_cpus=self.workers, runtime_env=env, include_dashboard=False,
                         log_to_driver=False)
            else:
                ray.init(address=None if self.address == "auto" else self.address, runtime_env=env)
        log.info("Ray: %s CPUs", ray.cluster_resources().get("CPU"))
        self.ray = ray
        return ray

    def map(self, fn: Callable, jobs: list) -> Iterator:
        ray = self._start()
        task = ray.remote(num_cpus=1)(fn)
        refs = [task.remote(job) for job in jobs]
        for ref in refs:  # in the jobs' order; the tasks run meanwhile
            yield ray.get(ref)


def make_executor(ray: str | None, workers: int | None):
    """The executor the options name: Ray with ``--ray``, else the process pool."""
    return RayExecutor(ray, workers) if ray else PoolExecutor(workers)


def tracked(results: Iterable, total: int, description: str = "conditions") -> Iterator:
    """``results`` under a rich progress bar."""
    from rich.progress import track

    yield from track(results, total=total, description=description)
