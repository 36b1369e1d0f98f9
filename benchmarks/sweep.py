"""Benchmark jobs as Ray tasks: a local Ray by default, a cluster with `address`, one CPU per job.

A benchmark hands `run_sweep` its job function and argument tuples and gets each result back as
soon as that job ends, to append it to its results file at once. A job whose worker raised or
died is run once more; if it fails again, `JobError` comes back in its place, naming the error,
so the caller records it instead of losing the job.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from config.numerics import NUMPY_SWITCH

ROOT = Path(__file__).resolve().parents[1]
RETRIES = 1
LOCAL_START_ATTEMPTS = 3
CLUSTER_EXCLUDES = [".git", ".venv", "runs", "docs", "benchmarks/results"]  # not uploaded to a cluster's workers


@dataclass(frozen=True)
class JobError:
    """A job that failed twice: what it raised, or how its worker died."""

    message: str


def run_sweep(
    function: Callable, jobs: Sequence[tuple], *, workers: int, address: str | None = None, desc: str = "jobs"
) -> Iterator[tuple[tuple, object]]:
    """(job, result or JobError) for every job, in the order they finish, with a progress bar.

    `workers`: CPUs of the local Ray this starts (ignored with `address`, where the cluster's
    CPUs decide); `address`: a running cluster ("auto", or "ray://head:10001"), to which this
    project's code is uploaded (its Python packages must be installed on the cluster's nodes).
    """
    if not jobs:
        return
    import ray

    _start(ray, workers, address)
    try:
        task = ray.remote(num_cpus=1, max_retries=RETRIES, retry_exceptions=True)(function)
        pending = {task.remote(*job): job for job in jobs}
        with tqdm(total=len(jobs), desc=desc) as progress:
            while pending:
                (done,), _ = ray.wait(list(pending), num_returns=1)
                job = pending.pop(done)
                progress.update()
                yield job, _result(ray, done)
    finally:
        ray.shutdown()


def _start(ray, workers: int, address: str | None) -> None:
    if address:
        runtime_env = {"working_dir": str(ROOT), "excludes": CLUSTER_EXCLUDES, "env_vars": _numerics_env()}
        ray.init(address=address, runtime_env=runtime_env, log_to_driver=False)
        return
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    for attempt in range(1, LOCAL_START_ATTEMPTS + 1):
        try:
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                log_to_driver=False,
                runtime_env={"env_vars": {"PYTHONPATH": path, **_numerics_env()}},
            )
            return
        except Exception as error:  # Ray gives its raylet 30 s to come up, which a loaded machine can miss
            ray.shutdown()
            if attempt == LOCAL_START_ATTEMPTS:
                raise RuntimeError(f"a local Ray did not start in {attempt} attempts (is the machine overloaded?): {error}") from error


def _numerics_env() -> dict[str, str]:
    """The driver's numpy kernel switch (config/numerics.py), for workers that do not inherit its environment."""
    return {NUMPY_SWITCH: os.environ[NUMPY_SWITCH]} if NUMPY_SWITCH in os.environ else {}


def _result(ray, ref) -> object:
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as error:  # the job raised, twice
        cause = error.cause if error.cause is not None else error
        return JobError(f"{type(cause).__name__}: {cause}")
    except ray.exceptions.RayError as error:  # its worker died (killed, out of memory), twice
        return JobError(f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else 'worker lost'}")
