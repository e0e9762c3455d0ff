import numpy as np
import pytest
import taichi as ti

from taichi_isph import scenarios


@pytest.mark.parametrize("dim", [2, 3])
def test_on_the_fly_coefficients_match_stored(ti_cpu, dim):
    """ppe_coefficients='on_the_fly' recomputes B_ij in every CG product instead of storing it: the same
    operator, so the same pressures and velocities to round-off after a few steps of a relaxing drop
    on a wall (liquid rows and wall rows both exercised)."""
    states = []
    for mode in ("stored", "on_the_fly"):
        sim, _ = scenarios.sessile_drop(60.0, radius_dx=8 if dim == 2 else 5, dim=dim, ppe_coefficients=mode)
        for _ in range(5):
            sim.step()
        states.append(sim.state())
        assert sim.pressure.iterations > 0
    a, b = states
    scale = np.abs(a["p"]).max()
    assert scale > 0
    assert np.abs(a["p"] - b["p"]).max() <= 1e-9 * scale
    assert np.abs(a["v"] - b["v"]).max() <= 1e-9 * max(np.abs(a["v"]).max(), 1e-30)


@pytest.mark.parametrize("wall_pressure", ["solved", "local"])
def test_single_precision_coefficients_match_stored(ti_cpu, wall_pressure):
    """ppe_coefficients='stored_f32' stores B_ij in single precision (half the bytes) and sums the diagonal from
    the same rounded values: the pressures of a relaxing sessile drop (liquid and wall rows) agree with f64
    storage to well within the solver's tolerance (cg_tol 1e-4), and the matrix stays symmetric."""
    states, sims = [], []
    for mode in ("stored", "stored_f32"):
        sim, _ = scenarios.sessile_drop(60.0, radius_dx=8, ppe_coefficients=mode, wall_pressure=wall_pressure,
                                        cg_tol=1e-10)
        for _ in range(5):
            sim.step()
        states.append(sim.state())
        sims.append(sim)
    a, b = states
    scale = np.abs(a["p"]).max()
    print(f"max |Δp| / max |p| = {np.abs(a['p'] - b['p']).max() / scale:.2e}")
    assert np.abs(a["p"] - b["p"]).max() <= 1e-5 * scale
    assert sims[1].pressure.B.dtype == ti.f32 and sims[0].pressure.B.dtype == ti.f64
    pr, nb, n = sims[1].pressure, sims[1].neighbours, sims[1].n
    B, nbr, start, count = pr.B.to_numpy(), nb.nbr.to_numpy(), nb.row_start.to_numpy(), nb.nn_kernel.to_numpy()
    solved = pr.solved.to_numpy()[:n].astype(bool)
    entries = {}
    for i in np.flatnonzero(solved):
        for k in range(start[i], start[i] + count[i]):
            entries[(i, int(nbr[k]))] = B[k]
    pairs = [(i, j) for (i, j) in entries if solved[j] and (j, i) in entries]
    assert pairs
    assert all(entries[(i, j)] == entries[(j, i)] for (i, j) in pairs)


def test_serial_solve_equals_the_parallel_one(ti_cpu):
    """A small system solves the PPE in one serial kernel (SimParams.cg_serial_entries), a large one as
    parallel kernels per CG iteration: the same Jacobi-PCG, so the same iterations and pressures to
    round-off (only the order of the reductions differs)."""
    from taichi_isph.particles import upload

    sim, _ = scenarios.sessile_drop(60.0, radius_dx=12)
    for _ in range(5):
        sim.step()
    n, pr = sim.n, sim.pressure
    p0 = sim.particles.p.to_numpy()
    out = {}
    for mode, entries in (("serial", 10**12), ("parallel", 0)):
        upload(sim.particles.p, p0)
        pr.serial_cg_entries = entries
        pr.solve(sim.dt, n, sim.gravity)
        assert pr.method == ("serial" if mode == "serial" else "jacobi")  # a sessile drop: too small for multigrid
        out[mode] = (pr.iterations, pr.residual, sim.particles.p.to_numpy()[:n])
    (it_s, res_s, p_s), (it_p, res_p, p_p) = out["serial"], out["parallel"]
    assert it_s > 3 and abs(it_s - it_p) <= 1
    assert res_s <= pr.tol and res_p <= pr.tol
    assert np.abs(p_s - p_p).max() <= 1e-8 * np.abs(p_p).max()


def test_serial_matvec_is_the_parallel_one(ti_cpu):
    """The benchmark's serial product (_cg_matvec_serial, the products as the serial solve runs them) computes
    the same d and q = A d as the parallel _cg_matvec: one repetition gives the same d·q; with β = 0 every
    repetition recomputes the same d = z, so ten give it again."""
    sim, _ = scenarios.sessile_drop(60.0, radius_dx=12)
    for _ in range(3):
        sim.step()
    n, pr = sim.n, sim.pressure
    dq_parallel = pr._cg_matvec(n, 0.0)
    q_parallel = pr.q.to_numpy()[:n]
    assert dq_parallel > 0.0
    for reps in (1, 10):
        pr.q.fill(0.0)
        dq = pr._cg_matvec_serial(n, 0.0, reps)
        assert dq == pytest.approx(dq_parallel, rel=1e-12)
        assert np.abs(pr.q.to_numpy()[:n] - q_parallel).max() <= 1e-12 * np.abs(q_parallel).max()


@pytest.mark.parametrize("dim", [2, 3])
def test_default_solver_tolerance_bounds_the_pressure_error(ti_cpu, dim):
    """cg_tol (default 1e-4, relative residual) against a solve to 1e-10 from the same warm start, after 30
    steps: the pressure error stays ≤ 0.2 % of the capillary pressure σ/R, on liquid and wall rows. Measured
    (2026-12-17): 2D sessile drop R0 = 20 dx, 0.12 % (liquid rows 0.09 %; 31 against 50 iterations); 3D free
    drop R = 10 dx, 0.012 % (10 against 17); at cg_tol 1e-6: 0.001 % and 0.00004 %."""
    from taichi_isph.particles import upload

    if dim == 2:
        sim, _ = scenarios.sessile_drop(60.0, radius_dx=20)
        radius = 20 * sim.params.dx
    else:
        sim = scenarios.free_drop(dim=3, radius_dx=10)
        radius = 10 * sim.params.dx
    for _ in range(30):
        sim.step()
    n, pr = sim.n, sim.pressure
    assert pr.tol == 1e-4
    p0 = sim.particles.p.to_numpy()
    out = []
    for tol in (pr.tol, 1e-10):
        upload(sim.particles.p, p0)
        pr.tol = tol
        pr.solve(sim.dt, n, sim.gravity)
        out.append((pr.iterations, sim.particles.p.to_numpy()[:n]))
    (it, p), (it_ref, p_ref) = out
    assert 0 < it < it_ref
    assert np.abs(p - p_ref).max() <= 2e-3 * sim.params.sigma / radius


@pytest.mark.parametrize("beta", [0.5, 1.2])
def test_wall_pressure_carries_the_adhesion_share(ti_cpu, beta):
    """Every solved WALL row holds p_w Σ_f B_wf = β_w Σ_f B_wf p_f + Σ_f B_wf ρ0 g·(x_w − x_f) with
    β_w = min(s_sl/s_ll, 1) (pressure.py), checked in NumPy from the positions after a solve to 1e-12; at
    β = 0.5 it differs from Adami's extrapolation (β_w = 1) by far more than the solve's error."""
    from scipy.spatial import cKDTree

    from taichi_isph.particles import LIQUID, WALL
    from taichi_isph.pressure import coefficients_np

    sim, _ = scenarios.sessile_drop(90.0, radius_dx=10, adhesion_ratio=beta, gravity=(0.0, -9.81))
    for _ in range(5):
        sim.step()
    sim.pressure.tol = 1e-12
    sim.pressure.solve(sim.dt, sim.n, sim.gravity)
    st, prm = sim.state(), sim.params
    share = min(beta, 1.0)
    x, p, kind = st["x"], st["p"], st["kind"]
    liq, walls = np.flatnonzero(kind == LIQUID), np.flatnonzero(kind == WALL)
    tree = cKDTree(x[liq])
    g = np.asarray(prm.gravity)
    lhs, rhs, adami, scale = [], [], [], np.abs(p[liq]).max()
    for w in walls:
        f = liq[tree.query_ball_point(x[w], 2.0 * prm.h)]
        if f.size == 0:
            continue
        r_wf = x[w] - x[f]
        r = np.linalg.norm(r_wf, axis=1)
        b = coefficients_np(r, prm.h, prm.dim, prm.mass, prm.rho0)
        hydro = np.sum(b * prm.rho0 * (r_wf @ g))
        lhs.append(p[w] * b.sum())
        rhs.append(share * np.sum(b * p[f]) + hydro)
        adami.append(np.sum(b * p[f]) + hydro)
    lhs, rhs, adami = map(np.asarray, (lhs, rhs, adami))
    assert len(lhs) > 20
    norm = np.abs(rhs).max()
    assert np.abs(lhs - rhs).max() <= 1e-8 * norm
    if beta < 1.0:
        assert np.abs(lhs - adami).max() >= 0.1 * norm and scale > 0


def _wall_pressure_force_x(sim) -> float:
    """The x-force of the WALL particles' pressure pairs on the liquid right of the drop's axis [N/m]
    (tools/wall_forces.py: the symmetric gradient with the run's wall pressure)."""
    from conftest import load_tool

    from taichi_isph.particles import LIQUID, WALL

    tool = load_tool("wall_forces")
    st = sim.state()
    liq, f = tool.wall_pair_forces(sim, np.flatnonzero(st["kind"] == WALL))
    right = st["x"][liq, 0] > st["x"][st["kind"] == LIQUID, 0].mean()
    return float(f[right, 1, 0].sum())


def test_local_wall_pressure_pushes_only_along_the_normal(ti_cpu):
    """The contact line's tangential line force (pressure.py; docs/measurements.md). On a flat wall, the solved
    wall pressure falls across the contact line of a spreading drop with the liquid pressure of its neighbours,
    and so pushes the liquid along the wall: the x-force of the wall's pressure pairs on the drop's right half is
    a sizeable fraction of σ. With wall_pressure='local' each pair takes the liquid particle's own pressure, so
    the wall only pushes along its normal: what is left is the lattice's corrugation, ≤ 2 % of σ."""
    forces = {}
    for mode in ("solved", "local"):
        sim, _ = scenarios.sessile_drop(30.0, radius_dx=12, adhesion_ratio=0.913, wall_pressure=mode, mu=0.02)
        for _ in range(150):
            sim.step()
        forces[mode] = _wall_pressure_force_x(sim) / sim.params.sigma
    print(f"wall pressure's x-force on the right half [σ]: solved {forces['solved']:+.4f}, "
          f"local {forces['local']:+.4f}")
    assert abs(forces["local"]) <= 0.02
    assert abs(forces["solved"]) >= 5.0 * abs(forces["local"])
