"""One Taichi runtime per test session: CPU, f64 (the validation precision)."""

import pytest

from taichi_isph import runtime

runtime.init("cpu", "f64")


@pytest.fixture(scope="session")
def ti_cpu():
    """Marker fixture: Taichi is initialised for the session (CPU, f64)."""
    return True
