"""Run independent closed-loop jobs in order or in worker processes (results in job order either way)."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from typing import Callable, Iterable

from quadmanip_gym.errors import UserError


def run_jobs(function: Callable, jobs: Iterable, n_jobs: int = 1, progress: Callable | None = None,
             weight: Callable | None = None) -> list:
    """`[function(job) for job in jobs]`, in `n_jobs` processes if > 1 (`function` must be a module-level
    function, the jobs picklable); `progress(weight(job))` (default 1) after each job."""
    if n_jobs < 1:
        raise UserError(f"n_jobs must be >= 1, got {n_jobs}")
    jobs = list(jobs)
    results = []

    def done(job, result):
        results.append(result)
        if progress is not None:
            progress(weight(job) if weight is not None else 1)

    if n_jobs == 1:
        for job in jobs:
            done(job, function(job))
    else:
        with ProcessPoolExecutor(n_jobs) as pool:
            for job, result in zip(jobs, pool.map(function, jobs)):
                done(job, result)
    return results
