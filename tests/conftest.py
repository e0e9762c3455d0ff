"""One Taichi runtime per test module: CPU, f64 (the validation precision).

Under pytest-xdist (``make test`` runs ``-n JOBS``) each test process takes its share of the cores as Taichi
threads (one each on a 2-core machine), unless ``TAICHI_ISPH_THREADS`` says otherwise."""

import importlib.util
import os
from pathlib import Path

import pytest

from taichi_isph import runtime

_workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
if _workers > 1 and "TAICHI_ISPH_THREADS" not in os.environ:
    os.environ["TAICHI_ISPH_THREADS"] = str(runtime.threads_per_process(_workers))

runtime.init("cpu", "f64")


@pytest.fixture(scope="session")
def ti_cpu():
    """Marker fixture: Taichi is initialised (CPU, f64)."""
    return True


@pytest.fixture(scope="module", autouse=True)
def _fresh_taichi_runtime():
    """A fresh Taichi runtime for each test module (``ti.init`` resets the last one). Taichi frees no SNode tree
    (a block of fields) before its runtime is reset and crashes at the 513th (measured with Taichi 1.7.4: a
    segmentation fault in ``from_numpy``); a Simulation takes 6 or more, so one runtime for the whole session ran
    out of them once the suite held ≈ 300 tests (2026-12-18). Module-scoped fixtures are built after this one."""
    runtime.init("cpu", "f64")
    yield


def load_tool(name: str):
    """A script of tools/ (not a package) imported as a module, for its tests."""
    path = Path(__file__).resolve().parents[1] / "tools" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"{name}_tool", path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    return tool


def dies_at_call(n: int, real):
    """``real`` wrapped so that its ``n``-th call raises KeyboardInterrupt: a job killed mid-run, at a sample of
    its observer (the resume tests)."""
    calls = [0]

    def wrapped(*a, **kw):
        calls[0] += 1
        if calls[0] == n:
            raise KeyboardInterrupt("killed")
        return real(*a, **kw)

    return wrapped
