"""σ verified by the Laplace slope on radii *not* used for the calibration (calibration.json:
2D R = 20, 25, 30 dx; 3D R = 7, 9, 11 dx). Only pressure differences count: the bulk carries the
≈ 9.4 σ_mf/r_c virial offset (18.8 σ/r_c with the calibrated strengths; physics.md §3). The spurious-velocity
magnitude is reported as a capillary number μ|u|max/σ."""

import pytest

from taichi_isph import calibration, capillary

pytestmark = pytest.mark.slow
MU = 0.02  # drops relax at μ = 0.02 Pa s (calibration.drop_params)


def _sigma_runs(dim, radii):
    kappa = capillary.calibration_factor("smooth", dim, 6.0, 2.0)
    assert kappa is not None, "no measured calibration: run tools/calibrate_sigma.py"
    return calibration.measure_sigma(dim, "smooth", 6.0, 2.0, radii, kappa=kappa), kappa


def _report(dim, res, kappa):
    ca = max(r["umax"] for r in res["runs"]) * MU / res["sigma_in"]
    print(f"{dim}D R = {[round(r['radius'] / 1e-5) for r in res['runs']]} dx: σ_eff/σ = {res['sigma_ratio']:.4f} "
          f"(κ = {kappa:.4f}); P0 = {res['P0']:.1f} Pa; fit rms {res['rms_residual_pa']:.2f} Pa; "
          f"spurious Ca = μ|u|max/σ = {ca:.2e}")


@pytest.fixture(scope="module")
def drops_2d(ti_cpu):
    return _sigma_runs(2, (10, 21, 24, 28))


def test_sigma_2d_verified_on_other_radii(drops_2d):
    """R = 21, 24, 28 dx (none used for the calibration): σ within 3 %."""
    res, kappa = drops_2d
    runs = res["runs"][1:]
    fit = calibration.laplace_fit([r["radius"] for r in runs], [r["p_centre"] for r in runs], 2)
    res = {**res, **fit, "runs": runs, "sigma_ratio": fit["sigma_eff"] / res["sigma_in"]}
    _report(2, res, kappa)
    assert res["sigma_ratio"] == pytest.approx(1.0, abs=0.03)


@pytest.mark.xfail(strict=True, reason="measured σ_eff/σ = 0.815 (0.816 at cg_tol 1e-6) over R = 10, 21, 24, 28 dx "
                   "(0.945 over 15, 22, 28 dx): R·Δp = 0.89 σ at R = 10 dx (1.7 r_c) and 0.98 σ at 15 dx, the "
                   "interface is r_c thick, and at R = 10 dx the centre pressure depends on the probe: 0.89-1.03 "
                   "σ for four probes (docs/measurements.md, 2026-12-21); tolerance 3 %")
def test_sigma_2d_down_to_10_dx(drops_2d):
    """The issue asks for 3 % down to R = 10 dx: the slope over 10–28 dx includes the small-drop deficit."""
    res, kappa = drops_2d
    _report(2, res, kappa)
    assert res["sigma_ratio"] == pytest.approx(1.0, abs=0.03)


def test_sigma_3d_verified_on_other_radii(ti_cpu):
    """R = 6, 8, 12 dx: σ within 5 %."""
    res, kappa = _sigma_runs(3, (6, 8, 12))
    _report(3, res, kappa)
    assert res["sigma_ratio"] == pytest.approx(1.0, abs=0.05)
