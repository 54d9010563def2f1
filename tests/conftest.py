"""Test-suite options.

``@pytest.mark.slow`` marks tests that take minutes (the 24-hour orbit). They are
skipped unless the ``-m`` expression names them: ``pytest -m slow`` runs only
them, ``pytest -m "slow or not slow"`` runs everything.

``@pytest.mark.fused`` marks tests that assert a backend's fused path engaged:
under ``NUMBA_DISABLE_JIT=1`` (kernels run as Python) there is none, and they
are skipped.
"""

from __future__ import annotations

import numba
import pytest


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "slow: takes minutes; run with pytest -m slow")
    config.addinivalue_line("markers", "fused: asserts the fused path (none under "
                                       "NUMBA_DISABLE_JIT=1, then skipped)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if numba.config.DISABLE_JIT:
        no_fused = pytest.mark.skip(reason="NUMBA_DISABLE_JIT=1: no fused path to assert")
        for item in items:
            if "fused" in item.keywords:
                item.add_marker(no_fused)
    if "slow" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="slow test: run with pytest -m slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
