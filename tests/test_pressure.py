import numpy as np
import pytest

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
