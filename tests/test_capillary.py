import math

import numpy as np
import pytest

from taichi_isph import capillary
from taichi_isph.params import SimParams
from taichi_isph.particles import BODY, LIQUID, WALL


def test_mean_field_reproduces_paper_eq5_constant():
    # paper eq. 5: σ = 0.0134825 π s_ll h_ratio^5 / Δx (3D, cosine profile)
    dx, rc = 1e-6, 4e-6
    sigma = capillary.mean_field_sigma(capillary.CosineProfile, 3, 1.0, rc, dx)
    assert sigma == pytest.approx(0.0134825 * math.pi * 4**5 / dx, rel=1e-4)


def test_mean_field_2d_and_virial_constants():
    # physics.md §3: 2D cosine 0.047568 s (r_c/dx)^4; virial −6.38 σ/r_c (2D), −7.06 σ/r_c (3D)
    cos = capillary.CosineProfile
    assert capillary.mean_field_sigma(cos, 2, 1.0, 4.0, 1.0) == pytest.approx(0.047568 * 4**4, rel=1e-4)
    for dim, ratio in ((2, -6.376), (3, -7.056)):
        sig = capillary.mean_field_sigma(cos, dim, 1.0, 4.0, 1.0)
        assert capillary.virial_pressure(cos, dim, 1.0, 4.0, 1.0) * 4.0 / sig == pytest.approx(ratio, rel=1e-3)
    sm = capillary.SmoothWellProfile
    sig = capillary.mean_field_sigma(sm, 2, 1.0, 6.0, 1.0)
    assert capillary.virial_pressure(sm, 2, 1.0, 6.0, 1.0) * 6.0 / sig == pytest.approx(-3 * math.pi, rel=1e-6)


def test_smooth_profile_is_c1_at_cutoff_and_cosine_is_not():
    eps = 1e-6
    sm, cos = capillary.SmoothWellProfile, capillary.CosineProfile
    assert abs(sm.shape(1 - eps)) < 1e-15 and abs((sm.shape(1 - eps) - sm.shape(1 - 2 * eps)) / eps) < 1e-9
    assert abs((cos.shape(1 - eps) - cos.shape(1 - 2 * eps)) / eps) > 1.0


@pytest.mark.parametrize("theta", [30.0, 90.0, 150.0])
def test_young_relation_eq6(theta):
    st = capillary.PairStrengths.from_sigma_theta(capillary.SmoothWellProfile, 2, 0.07, theta, 6.0, 2.0, 1.0,
                                                  kappa=0.5, wetting="young")
    assert (-st.s_ll + 2 * st.s_sl) / st.s_ll == pytest.approx(math.cos(math.radians(theta)), abs=1e-14)
    assert not st.wetting_calibrated


@pytest.mark.parametrize("dim, wall_pressure", [(2, "solved"), (2, "local"), (3, "solved")])
def test_wetting_map_interpolates_its_measured_points(dim, wall_pressure):
    pts = capillary.WETTING[("smooth", dim, 6.0, 2.0, wall_pressure)]  # measured by tools/calibrate_wetting.py
    for beta, theta in pts[1:-1]:
        b, from_map = capillary.wetting_ratio("smooth", dim, 6.0, 2.0, theta, wall_pressure=wall_pressure)
        assert from_map and b == pytest.approx(beta, rel=1e-9)


def test_wetting_map_is_the_default():
    st = capillary.PairStrengths.from_sigma_theta(capillary.SmoothWellProfile, 2, 0.07, 30.0, 6.0, 2.0, 1.0)
    assert st.wetting_calibrated
    # no map for the cosine profile (its line pins) or with wetting="young": Young's eq. 6
    assert capillary.wetting_ratio("cosine", 2, 4.0, 1.5, 60.0) == (pytest.approx(0.75), False)
    assert capillary.wetting_ratio("smooth", 3, 6.0, 2.0, 60.0, mode="young") == (pytest.approx(0.75), False)


def test_3d_has_its_own_wetting_map():
    """3D's map is measured on 3D plate bridges (tools/calibrate_wetting.py, set smooth-3d): the 3D pair sums make
    the same β wet more than in 2D (β = 0.92 reads 18.6° on the 3D bridge, 28.1° on the 2D map's), so a 30° wall
    takes a smaller β in 3D."""
    b3, from_map = capillary.wetting_ratio("smooth", 3, 6.0, 2.0, 30.0)
    b2, _ = capillary.wetting_ratio("smooth", 2, 6.0, 2.0, 30.0)
    assert from_map and b3 < b2 - 0.005


def test_local_walls_have_their_own_map():
    """wall_pressure='local' (pressure.py) reads ≈ 24° more than the solved walls at the same β: its own map,
    which cannot reach below ≈ 42° with β ≤ 1 (docs/measurements.md); outside it, a ValueError naming the range."""
    pts = capillary.WETTING[("smooth", 2, 6.0, 2.0, "local")]
    b_local, _ = capillary.wetting_ratio("smooth", 2, 6.0, 2.0, 60.0, wall_pressure="local")
    b_solved, _ = capillary.wetting_ratio("smooth", 2, 6.0, 2.0, 60.0)
    assert b_local > b_solved + 0.05
    lo = min(t for _, t in pts)
    with pytest.raises(ValueError, match=r"wall_pressure='local'; allowed: .* <= theta"):
        capillary.wetting_ratio("smooth", 2, 6.0, 2.0, lo - 5.0, wall_pressure="local")


def test_calibrated_strength_uses_measured_factor():
    k = capillary.calibration_factor("smooth", 2, 6.0, 2.0)
    assert k is not None and 0.3 < k < 0.8  # measured by tools/calibrate_sigma.py
    st = capillary.PairStrengths.from_sigma_theta(capillary.SmoothWellProfile, 2, 0.07, 90.0, 6.0, 2.0, 1.0)
    assert st.calibrated and st.kappa == k
    assert capillary.mean_field_sigma(capillary.SmoothWellProfile, 2, st.s_ll, 6.0, 1.0) * k == pytest.approx(0.07)


@pytest.mark.parametrize("theta", [0.0, 180.0, -5.0, 200.0])
def test_contact_angle_outside_range_rejected(theta):
    with pytest.raises(ValueError, match=r"theta.*0 < theta"):
        SimParams(theta_deg=theta)


@pytest.mark.parametrize("profile,viscosity", [("smooth", "monaghan"), ("cosine", "monaghan"), ("smooth", "morris")])
def test_pairwise_and_viscous_forces_conserve_momentum(ti_cpu, profile, viscosity):
    """Σ m a and Σ x × m a vanish to round-off for a random cloud of liquid and body particles.

    Body (rigid-grain) particles get the exact reaction of their pairwise and viscous forces on the
    liquid; fixed walls are an external momentum sink by design and are not part of this balance.
    Morris's viscosity (the paper's eq. 2) is not central: it conserves linear momentum only.
    """
    from taichi_isph.simulation import Simulation

    rng = np.random.default_rng(11)
    dx = 1e-5
    n = 600
    x = rng.uniform(0, 30 * dx, size=(n, 2)) + 5 * dx
    kind = np.where(rng.uniform(size=n) < 0.2, BODY, LIQUID).astype(np.int32)
    v = rng.normal(0, 0.1, size=(n, 2))
    p = SimParams(dim=2, dx=dx, profile=profile, viscosity=viscosity, theta_deg=60.0, gravity=(0.0, 0.0),
                  domain_hi=(40 * dx, 40 * dx),
                  neighbour_capacity=600)
    sim = Simulation(p, x, kind, v=v)
    sim.neighbours.build(sim.particles.x, n)
    sim.particles.a.fill(0)
    sim.viscosity.add(n)
    sim.capillary.add(n)
    a = sim.particles.a.to_numpy()[:n]
    m = p.mass
    force = m * a.sum(axis=0)
    torque = m * np.sum(x[:, 0] * a[:, 1] - x[:, 1] * a[:, 0])
    scale = m * np.abs(a).sum()
    assert np.abs(force).max() < 1e-12 * scale
    if viscosity == "morris":
        sim.particles.a.fill(0)
        sim.capillary.add(n)
        a = sim.particles.a.to_numpy()[:n]
        torque = m * np.sum(x[:, 0] * a[:, 1] - x[:, 1] * a[:, 0])
        scale = m * np.abs(a).sum()
    assert abs(torque) < 1e-12 * scale * 40 * dx


@pytest.mark.parametrize("dim", [2, 3])
def test_force_summed_in_the_neighbour_walk_equals_its_own_walk(ti_cpu, dim):
    """Simulation.step sums the pairwise force inside the neighbour build (one cell walk for both); it equals
    PairwiseForce.add's own walk (same cells, same order), liquid and body particles, to round-off: bit-identical
    until the sum went branch-free (2026-12-17), since when LLVM's fast-math contracts the two kernels' sums
    differently in 3D (measured: 1.5e-12 relative at most)."""
    from taichi_isph.simulation import Simulation

    rng = np.random.default_rng(5 + dim)
    dx, side = 1e-5, (24 if dim == 2 else 12)
    n = 500 if dim == 2 else 1200
    x = rng.uniform(0, side * dx, size=(n, dim)) + 7 * dx
    kind = np.where(rng.uniform(size=n) < 0.2, BODY, LIQUID).astype(np.int32)
    p = SimParams(dim=dim, dx=dx, theta_deg=60.0, gravity=(0.0,) * dim, domain_hi=((side + 14) * dx,) * dim,
                  periodic=(False,) * dim, domain_lo=(0.0,) * dim, neighbour_capacity=800)
    sim = Simulation(p, x, kind)
    sim.neighbours.build(sim.particles.x, n)
    sim.particles.a.fill(0)
    sim.capillary.add(n)
    own = sim.particles.a_pf.to_numpy()[:n]
    assert np.abs(own).max() > 0
    np.testing.assert_array_equal(sim.particles.a.to_numpy()[:n], own)  # add: a += the same term
    sim.particles.a_pf.fill(0)
    sim.neighbours.build(sim.particles.x, n, sim.capillary)
    np.testing.assert_allclose(sim.particles.a_pf.to_numpy()[:n], own, rtol=0, atol=1e-10 * np.abs(own).max())


@pytest.mark.parametrize("dim", [2, 3])
def test_walk_force_matches_brute_force_and_skips_fixed_walls(ti_cpu, dim):
    """The pairwise force summed in the neighbour walk equals a brute-force NumPy sum of eq. 3 over all pairs for
    liquid and body particles (liquid–liquid s_ll, liquid–solid s_sl, solid–solid 0), and is exactly 0 on fixed
    walls, whose sum the walk skips (nothing reads it: the wall is a momentum sink, its pressure rows use the
    liquid's a_pf). Solid rows far from the liquid are skipped too (their sum is 0, their list left empty)."""
    from scipy.spatial.distance import cdist

    from taichi_isph.simulation import Simulation

    rng = np.random.default_rng(17 + dim)
    dx, side = 1e-5, (24 if dim == 2 else 12)
    n = 500 if dim == 2 else 1200
    x = rng.uniform(0, side * dx, size=(n, dim)) + 7 * dx
    kind = rng.choice(np.array([LIQUID, WALL, BODY], np.int32), size=n, p=[0.6, 0.25, 0.15])
    slab = rng.uniform(0, side * dx, size=(n // 4, dim)) + 7 * dx  # solids 1-9 dx beyond the cloud along axis 0
    slab[:, 0] = rng.uniform((side + 8) * dx, (side + 16) * dx, size=len(slab))
    x = np.vstack([x, slab])
    kind = np.r_[kind, rng.choice(np.array([WALL, BODY], np.int32), size=len(slab), p=[0.7, 0.3])]
    n_cloud, n = n, len(x)
    p = SimParams(dim=dim, dx=dx, theta_deg=60.0, gravity=(0.0,) * dim, domain_hi=((side + 24) * dx,) * dim,
                  periodic=(False,) * dim, domain_lo=(0.0,) * dim, neighbour_capacity=800)
    sim = Simulation(p, x, kind)
    sim.particles.a_pf.fill(1.0)  # stale values: the walk must overwrite every row, walls with 0
    sim.neighbours.build(sim.particles.x, n, sim.capillary)
    got = sim.particles.a_pf.to_numpy()[:n]

    st = sim.capillary.strengths
    prof = capillary.get_profile(p.profile)
    r = cdist(x, x)
    liquid = kind == LIQUID
    s = np.where(liquid[:, None] & liquid[None, :], st.s_ll, np.where(liquid[:, None] | liquid[None, :], st.s_sl, 0.0))
    q = r / p.rc
    with np.errstate(divide="ignore", invalid="ignore"):
        mag = np.where((r > 0) & (q < 1), s * prof.shape(np.minimum(q, 1.0)) / np.where(r > 0, r, 1.0), 0.0)
    ref = np.einsum("ij,ijk->ik", mag, x[:, None, :] - x[None, :, :]) / p.mass
    moving = kind != WALL
    assert np.abs(ref[moving]).max() > 0
    np.testing.assert_allclose(got[moving], ref[moving], rtol=0, atol=1e-9 * np.abs(ref[moving]).max())
    assert not got[kind == WALL].any()

    # the kernel lists of the same walk: full rows for liquid particles; a solid's row full where a liquid particle
    # lies within 2h, and full or empty elsewhere (full where liquid lies in the cells its walk would visit); its
    # readers use only liquid neighbours
    rows = sim.neighbours.to_numpy(n)
    within = (r < 2 * p.h) & ~np.eye(n, dtype=bool)
    near_liquid = (within & liquid[None, :]).any(axis=1)
    empty = 0
    for i in range(n):
        got_i = sorted(rows[i].tolist())
        if liquid[i] or near_liquid[i] or got_i:
            assert got_i == np.flatnonzero(within[i]).tolist(), (i, kind[i])
        empty += not got_i and within[i].any()
    assert near_liquid[~liquid].any() and empty > 0.2 * (len(x) - n_cloud)  # the far slab's rows are left empty


def test_wetting_calibration_merges_a_partial_run_and_replaces_on_a_full_one():
    """tools/calibrate_wetting.py stores each point as it ends: a run with --betas replaces only its β values; each
    set's bridge gap at β."""
    from conftest import load_tool

    tool = load_tool("calibrate_wetting")
    old = [{"beta": b, "theta_measured": t} for b, t in ((0.9, 30.0), (0.5, 100.0), (0.2, 150.0))]
    new = [{"beta": 0.5, "theta_measured": 104.0}, {"beta": 0.7, "theta_measured": 70.0}]
    merged = tool.merge_points(old, new, partial=True)
    assert [(p["beta"], p["theta_measured"]) for p in merged] == [(0.9, 30.0), (0.7, 70.0), (0.5, 104.0),
                                                                   (0.2, 150.0)]
    assert [p["beta"] for p in tool.merge_points(old, new, partial=False)] == [0.7, 0.5]
    # the 3D map's bridges are 30 dx wide on the wetting side (a 20 dx bridge reads 5° too high there), 20 dx beyond
    gaps = {name: [gap(b) for b in betas] for name, *_, gap, betas in tool.SETS}
    assert gaps["smooth-3d"] == [30, 30, 20, 20, 20, 20, 20, 20] and set(gaps["smooth-2d"]) == {30}


def test_wetting_calibration_merges_points_measured_elsewhere(tmp_path, monkeypatch, capsys):
    """``--out`` writes each point to its own file (one job per β) and ``--merge`` stores such files into one set, by
    β; a point whose bridge is not the set's geometry at its β is refused with exit 2, the table left as it was."""
    import json

    from conftest import load_tool

    from taichi_isph import calibration

    tool = load_tool("calibrate_wetting")
    table = tmp_path / "calibration.json"
    table.write_text(json.dumps({"entries": [], "wetting": [{"name": "smooth-3d", "points": [
        {"beta": b, "theta_measured": t, "geometry": "3D plate bridge, gap 20 dx"} for b, t in ((0.92, 24.0),
                                                                                               (0.5, 105.0))]}]}))
    monkeypatch.setattr(calibration, "TABLE", table)
    measured = {0.92: 18.0, 0.86: 33.0}  # a stand-in for the bridges: --jobs 1 runs in this process
    monkeypatch.setattr(tool, "equilibrium_angle", lambda profile, beta, t_caps, gap, wp, dim, work=None: {
        "beta": beta, "theta_measured": measured[beta], "geometry": f"{dim}D plate bridge, gap {gap} dx"})
    out = tmp_path / "points"
    assert tool.main(["--only", "smooth-3d", "--betas", "0.92", "0.86", "--jobs", "1", "--out", str(out)]) == 0
    files = [str(out / f"smooth-3d_{b:g}.json") for b in measured]
    wrong = tmp_path / "wrong.json"  # β = 0.8 belongs to the 20 dx bridges
    wrong.write_text(json.dumps({"beta": 0.8, "theta_measured": 50.0, "geometry": "3D plate bridge, gap 30 dx"}))
    before = table.read_text()
    assert tool.main(["--only", "smooth-3d", "--merge", *files, str(wrong)]) == 2
    assert "does not belong to set smooth-3d" in capsys.readouterr().err and table.read_text() == before
    assert tool.main(["--merge", files[0]]) == 2  # which set?
    assert tool.main(["--only", "smooth-3d", "--merge", *files]) == 0
    (entry,) = json.loads(table.read_text())["wetting"]
    assert [(p["beta"], p["theta_measured"]) for p in entry["points"]] == [(0.92, 18.0), (0.86, 33.0), (0.5, 105.0)]
    assert entry["dim"] == 3 and entry["command"] == "python tools/calibrate_wetting.py --only smooth-3d"


def test_wetting_point_resumes_from_its_checkpoint(ti_cpu, tmp_path, monkeypatch):
    """A point killed mid-run (here: its 4th θ sample raises, after the checkpoint at the 2nd) and rerun with the
    same work folder gives the uninterrupted point exactly: the checkpoint restores the state, the θ history is cut
    at its time. A work folder of another run is refused. (A 2D bridge of 10 dx for 0.75 t_cap.)"""
    from conftest import dies_at_call, load_tool

    from taichi_isph import observers

    tool = load_tool("calibrate_wetting")
    run = ("smooth", 0.7, 0.75, 10, "solved", 2)
    whole = tool.equilibrium_angle(*run)
    real = observers.contact_angle_bridge
    work = tmp_path / "point.work"
    monkeypatch.setattr(observers, "contact_angle_bridge", dies_at_call(4, real))
    with pytest.raises(KeyboardInterrupt):
        tool.equilibrium_angle(*run, work_dir=str(work))
    monkeypatch.setattr(observers, "contact_angle_bridge", real)
    assert (work / "checkpoint.npz").exists()
    resumed = tool.equilibrium_angle(*run, work_dir=str(work))
    assert resumed["steps"] == whole["steps"]
    assert resumed["theta_measured"] == pytest.approx(whole["theta_measured"], rel=1e-10, abs=1e-10)
    assert resumed["theta_std"] == pytest.approx(whole["theta_std"], rel=1e-8, abs=1e-10)
    with pytest.raises(ValueError, match="holds the run"):
        tool.equilibrium_angle("smooth", 0.6, 0.75, 10, "solved", 2, work_dir=str(work))
