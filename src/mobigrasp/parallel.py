"""Run independent jobs in parallel: a local process pool by default, Ray when asked.

Used by the offline half (grasp generation, physics validation) to spread work over objects.
Both backends call the same picklable function on the same arguments, so for the same seeds they
return the same results in the same order.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Literal, TypeVar

from mobigrasp.errors import ConfigError, MobigraspError

__all__ = ["Backend", "run_jobs"]

Backend = Literal["local", "ray", "serial"]
R = TypeVar("R")


def _progress(total: int, desc: str, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="job", disable=not enabled, leave=False)


def run_jobs(
    fn: Callable[..., R],
    jobs: Sequence[tuple[Any, ...]],
    *,
    backend: Backend = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    desc: str = "jobs",
    progress: bool = True,
) -> list[R]:
    """Run ``fn(*args)`` for each ``args`` in ``jobs``; results in the order of ``jobs``.

    Args:
        backend: ``local`` (process pool, ``workers`` processes, default the CPU count),
            ``ray`` (a Ray cluster at ``ray_address`` or ``RAY_ADDRESS``; a local instance when
            neither is set) or ``serial`` (this process, for debugging).
        progress: show a progress bar on stderr.
    """
    if backend not in ("local", "ray", "serial"):
        raise ConfigError(f"unknown backend {backend!r}; choose local, ray or serial")
    if not jobs:
        return []
    results: list[Any] = [None] * len(jobs)
    bar = _progress(len(jobs), desc, progress)
    try:
        if backend == "serial" or (backend == "local" and (workers == 1 or len(jobs) == 1)):
            for i, args in enumerate(jobs):
                results[i] = fn(*args)
                bar.update()
        elif backend == "local":
            n = min(workers or os.cpu_count() or 1, len(jobs))
            with ProcessPoolExecutor(max_workers=n) as pool:
                futures = {pool.submit(fn, *args): i for i, args in enumerate(jobs)}
                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    bar.update()
        else:
            results = _run_ray(fn, jobs, ray_address, bar)
    finally:
        bar.close()
    return results


def _run_ray(
    fn: Callable[..., Any], jobs: Sequence[tuple[Any, ...]], address: str | None, bar: Any
) -> list[Any]:
    try:
        import ray
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise MobigraspError("the ray backend needs Ray: pip install 'mobigrasp[ray]'") from e
    address = address or os.environ.get("RAY_ADDRESS")
    started = False
    if not ray.is_initialized():
        ray.init(
            address=address,
            include_dashboard=False,
            log_to_driver=False,
            ignore_reinit_error=True,
            configure_logging=False,
        )
        started = True
    try:
        remote = ray.remote(fn)
        refs = [remote.remote(*args) for args in jobs]
        index = {ref: i for i, ref in enumerate(refs)}
        results: list[Any] = [None] * len(jobs)
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                results[index[ref]] = ray.get(ref)
                bar.update()
        return results
    finally:
        if started:
            ray.shutdown()
