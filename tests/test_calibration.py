"""The Laplace-slope tools behind the σ calibration (taichi_isph/calibration.py). The verification of σ on
static drops itself is the validation case ``laplace`` (validation/laplace.py), asserted at ci in
tests/test_cases_smoke.py."""

import json
import math

import numpy as np
import pytest

from taichi_isph import calibration


@pytest.mark.parametrize("dim", [2, 3])
def test_laplace_fit_recovers_sigma_and_bulk_pressure(dim):
    c = 1.0 if dim == 2 else 2.0
    radii = np.array([10, 15, 21, 24, 28]) * 1e-5
    p = 22554.0 + c * 0.072 / radii + np.array([0.3, -0.2, 0.1, -0.4, 0.2])
    fit = calibration.laplace_fit(radii, p, dim)
    assert fit["sigma_eff"] == pytest.approx(0.072, rel=2e-3)
    assert fit["P0"] == pytest.approx(22554.0, abs=1.0)
    assert 0.0 < fit["rms_residual_pa"] < 0.4


def test_laplace_fit_of_an_unsampled_run_is_nan():
    fit = calibration.laplace_fit([1e-4, 2e-4, 3e-4], [1.0, float("nan"), 2.0], 2)
    assert all(math.isnan(v) for v in fit.values())


def test_bulk_pressure_is_the_calibration_intercept_at_calibrated_strengths(tmp_path):
    entry = {"name": "x", "profile": "smooth", "dim": 2, "rc_over_dx": 6.0, "h_over_dx": 2.0, "kappa": 0.5,
             "P0_pa": 11000.0}
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps({"entries": [entry]}))
    assert calibration.calibrated_bulk_pressure("smooth", 2, 6.0, 2.0, path) == pytest.approx(22000.0)
    assert calibration.calibrated_bulk_pressure("smooth", 3, 6.0, 2.0, path) is None
    assert calibration.calibrated_bulk_pressure("smooth", 2, 6.0, 2.0, tmp_path / "missing.json") is None


def test_every_stored_calibration_has_a_bulk_pressure():
    for (profile, dim, rc, h) in calibration.load_table():
        p0 = calibration.calibrated_bulk_pressure(profile, dim, rc, h)
        assert p0 is not None and p0 > 0, (profile, dim, rc, h)


def _ideal_slab(dim: int, width: int, thickness: int, rc_over_dx: float, s: float = 1.0):
    """A stand-in Simulation: the unrelaxed lattice slab of ``calibration.slab_params`` at p = 0."""
    import types

    from taichi_isph import geometry

    dx = 1e-5
    sp = calibration.slab_params(dim, width * dx, thickness * dx, dx, rc_over_dx=rc_over_dx)
    lo = np.r_[np.zeros(dim - 1), 20 * dx]  # slab_params leaves 20 dx of room on either side
    x = geometry.lattice_box(lo, lo + np.r_[np.full(dim - 1, width * dx), thickness * dx], dx)
    return types.SimpleNamespace(params=sp, strengths=types.SimpleNamespace(s_ll=s),
                                 state=lambda: {"x": x, "p": np.zeros(len(x))})


@pytest.mark.parametrize("dim", [2, 3])
def test_kirkwood_buff_sigma_converges_to_the_mean_field_integral(dim):
    """On an ideal lattice slab at p = 0 the mechanical σ of the pairwise force is a lattice sum of Kirkwood and
    Buff's integral (physics.md §3: σ = −(n²/3)∫r³F dr in 2D, −(πn²/8)∫r⁴F dr in 3D): its error is second order in
    dx/r_c, measured 3.57 / 1.50 / 0.83 % at r_c = 6 / 9 / 12 dx in both dimensions (slabs 60 × 50 dx, 26² × 40 dx).
    Here r_c = 6 and 9 dx on smaller slabs (3D: 20² × 30 dx, still ≥ 2 r_c across)."""
    from taichi_isph import capillary

    err = []
    for rc in (6.0, 9.0):
        sim = _ideal_slab(dim, 60 if dim == 2 else 20, 50 if dim == 2 else 30, rc)
        kb = calibration.kirkwood_buff_sigma(sim)
        assert kb["sigma_pressure"] == 0.0
        sp = sim.params
        mf = capillary.mean_field_sigma(capillary.get_profile(sp.profile), dim, 1.0, sp.rc, sp.dx)
        err.append(kb["sigma"] / mf - 1.0)
    assert 0.0 < err[1] < 0.02 and err[0] / err[1] == pytest.approx((9.0 / 6.0) ** 2, rel=0.15), err


def test_kirkwood_buff_sigma_refuses_a_box_that_is_not_a_slab():
    sim = _ideal_slab(2, 30, 30, 6.0)
    sim.params = calibration.drop_params(2, 1e-4, 1e-5)  # periodic nowhere
    with pytest.raises(ValueError, match="periodic along every axis but 1"):
        calibration.kirkwood_buff_sigma(sim)


def test_measure_sigma_rejects_an_unknown_shape():
    with pytest.raises(ValueError, match="allowed 'drop', 'bubble'"):
        calibration.measure_sigma(2, "smooth", 6.0, 2.0, (20, 25, 30), shapes=("torus",))


def test_laplace_factor_per_shape():
    assert [calibration.laplace_factor(2, s) for s in ("drop", "bubble")] == [1.0, 1.0]
    assert [calibration.laplace_factor(3, s) for s in ("drop", "bubble", "cylinder", "cylinder_bubble")] == [
        2.0, 2.0, 1.0, 1.0]
    assert [calibration.curvature_sign(s) for s in ("cylinder", "cylinder_bubble")] == [1.0, -1.0]
    with pytest.raises(ValueError, match="needs dim=3"):
        calibration.laplace_factor(2, "cylinder")
    with pytest.raises(ValueError, match="needs dim=3"):
        calibration.measure_sigma(2, "smooth", 6.0, 2.0, (20, 25, 30), shapes=("cylinder",))


def test_laplace_fit_over_spheres_and_cylinders():
    """One fit over runs of different Laplace factors: 2σ/R for spheres, σ/R for cylinders, either sign."""
    radii = np.array([18.0, 22.0, -18.0, -22.0, 26.0]) * 1e-5
    c = np.array([2.0, 2.0, 1.0, 1.0, 1.0])
    p = 11532.0 + c * 0.0364 / radii
    fit = calibration.laplace_fit(radii, p, 3, c)
    assert fit["sigma_eff"] == pytest.approx(0.0364, rel=1e-9) and fit["P0"] == pytest.approx(11532.0)
    assert fit["rms_residual_pa"] < 1e-6


@pytest.mark.parametrize("bubble", [False, True])
def test_cylinder_lattice_and_box(bubble):
    """A rod is the lattice within R of the box axis, a void the periodic box's lattice beyond it; both periodic
    along z over 14 dx (> 2 r_c), a void's box 2R + 34 dx wide."""
    dx, R = 1e-5, 18e-5
    sp = calibration.cylinder_params(R, dx, bubble)
    assert sp.dim == 3 and sp.periodic == ((True, True, True) if bubble else (False, False, True))
    assert sp.domain_hi[2] == pytest.approx(calibration.CYLINDER_LENGTH_DX * dx)
    x, axis = calibration.cylinder_points(sp, R, bubble)
    r = np.linalg.norm(x[:, :2] - axis, axis=1)
    assert (r >= R).all() if bubble else (r < R).all()
    n_rod = math.pi * (R / dx) ** 2 * calibration.CYLINDER_LENGTH_DX
    if bubble:
        assert sp.domain_hi[0] == pytest.approx(2 * R + 34 * dx)
        n_box = round(sp.domain_hi[0] / dx) ** 2 * calibration.CYLINDER_LENGTH_DX
        assert len(x) == pytest.approx(n_box - n_rod, rel=0.01)
    else:
        assert len(x) == pytest.approx(n_rod, rel=0.01)


def test_laplace_case_refuses_a_cylinder_in_2d():
    from validation.laplace import Params

    assert Params(dim=3, shape="cylinder_bubble").shape == "cylinder_bubble"
    with pytest.raises(ValueError, match="a cylinder in 3D only"):
        Params(dim=2, shape="cylinder")
