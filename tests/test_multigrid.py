"""The aggregation-multigrid preconditioner of the PPE (taichi_isph/multigrid.py): its grid hierarchy, the
Galerkin coarse matrix against Pᵀ A P built here from the lists, the symmetry and positivity of the V-cycle
(both forms), and a multigrid-preconditioned solve against the Jacobi one."""

import numpy as np
import pytest

from taichi_isph import multigrid, scenarios
from taichi_isph.particles import upload


def test_level_grids_coarsen_by_two_and_respect_periodic_axes():
    grids = multigrid.level_grids([40, 40], 1, (False, False), max_cells=10**6)
    assert [g.tolist() for g in grids] == [[40, 40], [20, 20], [10, 10], [5, 5]]  # stops at ≤ 64 cells
    assert [g.tolist() for g in multigrid.level_grids([22, 22, 22], 2, (False,) * 3, 10**6)] == [
        [11, 11, 11], [6, 6, 6], [3, 3, 3]]
    # a periodic axis must divide into blocks, keep ≥ 3 cells and halve evenly; else the grid stops there
    assert multigrid.level_grids([21, 30], 2, (True, False), 10**6) is None
    assert [g.tolist() for g in multigrid.level_grids([24, 40], 1, (True, False), 10**6)] == [
        [24, 40], [12, 20], [6, 10]]
    assert [g.tolist() for g in multigrid.level_grids([14, 40], 1, (True, False), 10**6)] == [[14, 40], [7, 20]]
    assert multigrid.level_grids([2000, 2000], 1, (False, False), max_cells=10**6) is None
    assert multigrid.level_grids([45, 40], 1, (True, False), 10**6) is None  # coarsest would be 1,800 cells


@pytest.fixture(scope="module")
def drop(ti_cpu):
    """A 2D sessile drop on a wall (periodic along it) after a few steps, multigrid forced on."""
    sim, _ = scenarios.sessile_drop(60.0, radius_dx=20, cg_preconditioner="multigrid", cg_serial_entries=0)
    for _ in range(4):
        sim.step()
    assert sim.pressure.mg is not None and sim.pressure.mg.levels == 2 and sim.pressure.iterations > 0
    return sim


def _fine_matrix(sim) -> np.ndarray:
    """A of the PPE (solved rows and columns only) as a dense array, from the stored lists."""
    nb, pr, n = sim.neighbours, sim.pressure, sim.n
    start, count = nb.row_start.to_numpy()[:n], nb.nn_kernel.to_numpy()[:n]
    nbr, B = nb.nbr.to_numpy(), pr.B.to_numpy()
    solved, diag = pr.solved.to_numpy()[:n].astype(bool), pr.diag.to_numpy()[:n]
    A = np.zeros((n, n))
    for i in np.flatnonzero(solved):
        A[i, i] = diag[i]
        for k in range(start[i], start[i] + count[i]):
            if solved[nbr[k]]:
                A[i, nbr[k]] -= B[k]
    return A, solved


def _coarse_matrix(mg, level: int = 0) -> np.ndarray:
    """The stencil of one coarse level as a dense cell × cell array (periodic axes wrapped)."""
    dims = mg.grids[level]
    base = int(mg.base.to_numpy()[level])
    stencil = mg.A.to_numpy()[base:base + int(np.prod(dims))]
    periodic = mg.nb.periodic
    m = int(np.prod(dims))
    strides = np.cumprod([1, *dims[:-1]])
    out = np.zeros((m, m))
    for I in range(m):
        c = (I // strides) % dims
        for s in range(stencil.shape[1]):
            if stencil[I, s] == 0.0:
                continue
            off = (s // 3 ** np.arange(len(dims))) % 3 - 1
            cj = c + off
            for a, per in enumerate(periodic):
                if per:
                    cj[a] %= dims[a]
            assert np.all((cj >= 0) & (cj < dims)), "a stencil entry points outside the grid"
            out[I, int(cj @ strides)] += stencil[I, s]
    return out


def test_coarse_matrix_is_the_galerkin_product(drop):
    sim = drop
    mg, n = sim.pressure.mg, sim.n
    mg.setup(n)
    A, solved = _fine_matrix(sim)
    agg = mg.agg.to_numpy()[:n]
    P = np.zeros((n, mg.cells[0]))
    P[np.flatnonzero(solved), agg[solved]] = 1.0
    expected = P.T @ A @ P
    got = _coarse_matrix(mg, 0)
    assert np.abs(got - expected).max() <= 1e-12 * np.abs(expected).max()
    assert np.allclose(got, got.T, rtol=0, atol=1e-12 * np.abs(got).max())
    if mg.levels > 1:  # level 2 from level 1 by 2^d blocks
        dims = mg.grids[0]
        strides = np.cumprod([1, *dims[:-1]])
        coarse = mg.grids[1]
        cstrides = np.cumprod([1, *coarse[:-1]])
        P2 = np.zeros((mg.cells[0], mg.cells[1]))
        for I in range(mg.cells[0]):
            P2[I, int(((I // strides) % dims) // 2 @ cstrides)] = 1.0
        want2 = P2.T @ got @ P2
        assert np.abs(_coarse_matrix(mg, 1) - want2).max() <= 1e-12 * np.abs(want2).max()


@pytest.mark.parametrize("additive", [True, False])
def test_v_cycle_is_symmetric_positive_definite(drop, additive, monkeypatch):
    """PCG needs M⁻¹ symmetric positive definite: u·M⁻¹v = v·M⁻¹u and u·M⁻¹u > 0 for random u, v."""
    monkeypatch.setattr(multigrid, "ADDITIVE", additive)
    sim = drop
    mg, pr, n = sim.pressure.mg, sim.pressure, sim.n
    mg.setup(n)
    solved = pr.solved.to_numpy()[:n].astype(bool)
    rng = np.random.default_rng(3)
    cap = sim.particles.capacity

    def apply(u):
        full = np.zeros(cap)
        full[:n] = np.where(solved, u, 0.0)
        upload(pr.r, full)
        mg.apply(n)
        return pr.z.to_numpy()[:n]

    u, v = rng.standard_normal(n), rng.standard_normal(n)
    u[~solved] = v[~solved] = 0.0
    Mu, Mv = apply(u), apply(v)
    assert abs(u @ Mv - v @ Mu) <= 1e-10 * abs(u @ Mv)
    assert u @ Mu > 0 and v @ Mv > 0


def test_multigrid_solve_matches_jacobi_in_fewer_iterations(ti_cpu, monkeypatch):
    """A free 2D drop of 7,800 particles (R = 50 dx), the step's solve from the last pressures (the warm
    start of a run): the same pressures to the solver's tolerance, in fewer iterations (the gain grows with
    the drop: 2D 1e5 particles, 168 against 30 per step in bench runs). The V-cycle inside the CG
    iteration's kernel (CPU, serial coarse cycle) and as separate kernels level by level (the GPU's path)
    take the same iterations to the same pressures."""
    from taichi_isph import LIQUID, geometry
    from taichi_isph.calibration import drop_params
    from taichi_isph.simulation import Simulation

    dx, R = 1e-5, 50e-5
    params = drop_params(2, R, dx, cg_preconditioner="multigrid", cg_serial_entries=0, cg_tol=1e-6)
    x = geometry.ball(np.asarray(params.domain_hi) / 2.0, R, dx)
    sim = Simulation(params, x, np.full(len(x), LIQUID, np.int32))
    for _ in range(3):
        sim.step()
    pr, n = sim.pressure, sim.n
    p0 = sim.particles.p.to_numpy()
    out = {}
    mg = pr.mg
    assert mg is not None and mg.levels >= 3
    for name, pre, serial_cells in (("jacobi", None, multigrid.SERIAL_CELLS), ("multigrid", mg, multigrid.SERIAL_CELLS),
                                    ("multigrid", mg, 0)):
        monkeypatch.setattr(multigrid, "SERIAL_CELLS", serial_cells)
        upload(sim.particles.p, p0)  # warm start from the last step, as in a run
        pr.mg = pre
        assert pre is None or pre.in_one_task(n) == (serial_cells > 0)
        pr.solve(sim.dt, n, sim.gravity)
        assert pr.method == name
        out[name if serial_cells else "levelwise"] = (pr.iterations, pr.residual, sim.particles.p.to_numpy()[:n])
    pr.mg = mg
    it_l, _, p_l = out["levelwise"]
    assert it_l == out["multigrid"][0]
    assert np.abs(p_l - out["multigrid"][2]).max() <= 1e-12 * np.abs(p_l).max()
    (it_j, res_j, p_j), (it_m, res_m, p_m) = out["jacobi"], out["multigrid"]
    print(f"warm-start CG iterations: Jacobi {it_j}, multigrid {it_m}")
    assert res_j <= pr.tol and res_m <= pr.tol
    assert it_m <= 0.8 * it_j, (it_m, it_j)  # measured 43 against 65 (additive form)
    assert np.abs(p_m - p_j).max() <= 1e-4 * np.abs(p_j).max()


def test_serial_and_parallel_coarse_cycles_agree(drop, monkeypatch):
    """Small coarse grids run the cycle as one serial task (SERIAL_CELLS), large ones level by level in
    parallel loops: the same per-cell arithmetic, so the same z."""
    sim = drop
    mg, pr, n = sim.pressure.mg, sim.pressure, sim.n
    mg.setup(n)
    rng = np.random.default_rng(5)
    solved = pr.solved.to_numpy()[:n].astype(bool)
    r = np.zeros(sim.particles.capacity)
    r[:n] = np.where(solved, rng.standard_normal(n), 0.0)
    out = []
    for cells in (10**9, 0):
        monkeypatch.setattr(multigrid, "SERIAL_CELLS", cells)
        upload(pr.r, r)
        mg.apply(n)
        out.append(pr.z.to_numpy()[:n])
    assert np.abs(out[0] - out[1]).max() <= 1e-14 * np.abs(out[0]).max()


def test_multigrid_with_single_precision_coefficients(ti_cpu):
    """The V-cycle's Galerkin matrices are built from the stored B_ij; stored in single precision
    (ppe_coefficients='stored_f32') the multigrid-preconditioned solve gives the f64-storage pressures to 1e-5."""
    p = []
    for mode in ("stored", "stored_f32"):
        sim, _ = scenarios.sessile_drop(60.0, radius_dx=20, cg_preconditioner="multigrid", cg_serial_entries=0,
                                        ppe_coefficients=mode, cg_tol=1e-10)
        for _ in range(4):
            sim.step()
        assert sim.pressure.method == "multigrid"
        p.append(sim.state()["p"])
    assert np.abs(p[0] - p[1]).max() <= 1e-5 * np.abs(p[0]).max()
