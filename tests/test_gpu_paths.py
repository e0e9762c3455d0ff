"""The GPU code paths, run on the CPU. No GPU is lent to this project's CI, but what ``--arch gpu`` changes in
the engine is chosen by ``runtime.on_cpu()`` alone: the neighbour scatter by atomics (order not fixed), the
PPE solved by one launch of parallel loops per CG iteration (never the serial kernel), and the multigrid's
coarse levels one kernel each (never the serial coarse cycle, never inside the CG iteration's kernel). With
``on_cpu`` patched to False these paths run here and must give the physics of the CPU paths: the same
pressures and motion to the CG tolerance (cg_tol = 1e-4); they need not agree to the bit (sums may run in other
orders), though at these sizes on 2 threads they do. Two threads and parallel loops here, whatever the test
process's share of the cores: one thread would compile every loop serial (``runtime.serialize_loops``), and the
atomic scatter would then never run concurrently."""

import numpy as np
import pytest

from taichi_isph import runtime, scenarios


@pytest.fixture(scope="module", autouse=True)
def _parallel_runtime():
    """After conftest's runtime of this module: two threads, parallel loops."""
    runtime.init("cpu", "f64", threads=2, serial_loops=False)
    yield


def _both(monkeypatch, build, steps):
    """(CPU-path sim, GPU-path sim), each built by ``build()`` and advanced ``steps`` steps."""
    sims = []
    for gpu in (False, True):
        with monkeypatch.context() as m:
            if gpu:
                m.setattr(runtime, "on_cpu", lambda: False)
            sim = build()
            x0 = sim.state()["x"]
            for _ in range(steps):
                sim.step()
            sims.append((sim, x0))
    return sims


def _agree(cpu, gpu, rel):
    (a, xa0), (b, xb0) = cpu, gpu
    sa, sb = a.state(), b.state()
    np.testing.assert_array_equal(xa0, xb0)
    da, db = sa["x"] - xa0, sb["x"] - xb0
    assert np.abs(da).max() > 0
    assert np.abs(da - db).max() <= rel * np.abs(da).max(), "displacement"
    assert np.abs(sa["v"] - sb["v"]).max() <= rel * np.abs(sa["v"]).max(), "velocity"
    # pressure differences: the bulk's virial offset is the same in both and carries no physics
    pa, pb = sa["p"] - np.median(sa["p"]), sb["p"] - np.median(sb["p"])
    assert np.abs(pa - pb).max() <= rel * np.abs(pa).max(), "pressure"


def test_gpu_paths_sessile_drop(ti_cpu, monkeypatch):
    """Walls, pairwise adhesion and a free surface: the parallel Jacobi-PCG and the atomic neighbour scatter."""
    cpu, gpu = _both(monkeypatch, lambda: scenarios.sessile_drop(60.0, radius_dx=10, mu=0.02)[0], 30)
    assert cpu[0].pressure.method == "serial"
    assert gpu[0].pressure.method == "jacobi"
    assert cpu[0].neighbours.deterministic and not gpu[0].neighbours.deterministic
    _agree(cpu, gpu, 1e-3)


@pytest.mark.parametrize("dim, radius_dx", [(2, 12), (3, 6)])
def test_gpu_paths_multigrid_drop(ti_cpu, monkeypatch, dim, radius_dx):
    """The V-cycle preconditioner with its coarse levels as parallel kernels (the CPU runs them serially, inside
    the CG iteration's kernel). No serial solve on either path (cg_serial_entries = 0), so both use the V-cycle."""
    def build():
        return scenarios.free_drop(dim=dim, radius_dx=radius_dx, shape="ellipse", eps=0.1, mu=0.02,
                                   cg_preconditioner="multigrid", cg_serial_entries=0)

    cpu, gpu = _both(monkeypatch, build, 15)
    assert cpu[0].pressure.method == gpu[0].pressure.method == "multigrid"
    mg_cpu, mg_gpu = cpu[0].pressure.mg, gpu[0].pressure.mg
    assert mg_cpu.serial_coarse and not mg_gpu.serial_coarse
    assert not mg_gpu.in_one_task(gpu[0].n)
    _agree(cpu, gpu, 1e-3)
