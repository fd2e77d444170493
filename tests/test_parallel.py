"""The local backend returns results in job order, same as serial."""

from __future__ import annotations

import pytest

from mobigrasp.errors import ConfigError
from mobigrasp.parallel import run_jobs


def _square_plus(x: int, y: int) -> int:
    return x * x + y


def test_local_equals_serial() -> None:
    jobs = [(i, 10 - i) for i in range(8)]
    serial = run_jobs(_square_plus, jobs, backend="serial", progress=False)
    local = run_jobs(_square_plus, jobs, backend="local", workers=2, progress=False)
    assert serial == local == [i * i + 10 - i for i in range(8)]


def test_unknown_backend() -> None:
    with pytest.raises(ConfigError, match="local, ray or serial"):
        run_jobs(_square_plus, [(1, 2)], backend="dask")  # type: ignore[arg-type]
