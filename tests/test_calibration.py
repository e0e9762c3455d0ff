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
