"""σ verified by the Laplace slope on radii *not* used for the calibration
(calibration.json: 2D R = 10, 15, 20, 25, 30 dx; 3D R = 7, 9, 11 dx). Only pressure differences count:
the bulk carries the ≈ 9.4 σ/r_c virial offset (physics.md §3)."""

import pytest

from taichi_isph import calibration, capillary

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("dim,radii,tol", [(2, (12, 18, 27), 0.03), (3, (6, 8, 12), 0.05)])
def test_calibrated_sigma_verified_on_other_radii(ti_cpu, dim, radii, tol):
    profile = "smooth"
    kappa = capillary.calibration_factor(profile, dim, 6.0, 2.0)
    assert kappa is not None, "no measured calibration: run tools/calibrate_sigma.py"
    res = calibration.measure_sigma(dim, profile, 6.0, 2.0, radii, kappa=kappa)
    ca = max(r["umax"] for r in res["runs"]) * 0.02 / res["sigma_in"]  # drops use μ = 0.02 Pa s
    print(f"{dim}D σ_eff/σ = {res['sigma_ratio']:.4f} (κ = {kappa:.4f}); P0 = {res['P0']:.1f} Pa; "
          f"fit rms {res['rms_residual_pa']:.2f} Pa; spurious Ca = μ|u|max/σ = {ca:.2e}")
    assert res["sigma_ratio"] == pytest.approx(1.0, abs=tol)
