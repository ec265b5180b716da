"""Shared fixtures of the optimization tests."""

import pytest
from threadpoolctl import threadpool_limits

SMALL_MODEL_TESTS = ("test_sensitivity", "test_sensitivity_cli", "test_surrogates")


@pytest.fixture(autouse=True)
def _one_blas_thread(request: pytest.FixtureRequest):
    """Surrogate fits on small matrices: extra BLAS threads only add contention (2 cores)."""
    if request.module.__name__.rsplit(".", 1)[-1] not in SMALL_MODEL_TESTS:
        yield
        return
    with threadpool_limits(1):
        yield
