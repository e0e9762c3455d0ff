"""Wall slip of the viscous forces (viscosity.py): a no-slip wall brakes a liquid layer sliding along it, a free-slip
wall does not. CPU, f64."""

import numpy as np
import pytest

from taichi_isph import geometry, scenarios
from taichi_isph.params import SimParams
from taichi_isph.particles import LIQUID, WALL
from taichi_isph.simulation import Simulation


def _sliding_layer(wall_slip: str, steps: int = 40) -> float:
    """A 2D liquid layer 6 dx deep on a floor, periodic along the floor, sliding at U with no gravity and no surface
    tension; returns its x-momentum after ``steps`` steps over its initial one."""
    dx, width, depth, U = 1e-4, 16, 6, 0.01
    base = dict(dim=2, dx=dx, sigma=0.0, mu=1e-3, gravity=(0.0, 0.0), wall_slip=wall_slip)
    layers = scenarios.wall_layers(SimParams(**base))
    params = SimParams(**base, domain_lo=(0.0, -(layers + 1) * dx), domain_hi=(width * dx, 3 * depth * dx),
                       periodic=(True, False))
    liquid = geometry.lattice_box((0.0, 0.0), (width * dx, depth * dx), dx)
    floor = geometry.lattice_box((0.0, -layers * dx), (width * dx, 0.0), dx)
    x = np.vstack([liquid, floor])
    kind = np.r_[np.full(len(liquid), LIQUID), np.full(len(floor), WALL)].astype(np.int32)
    v = np.zeros_like(x)
    v[kind == LIQUID, 0] = U
    sim = Simulation(params, x, kind, v=v)
    for _ in range(steps):
        sim.step()
    s = sim.state()
    return float(s["v"][s["kind"] == LIQUID, 0].sum() / (U * len(liquid)))


def test_free_slip_wall_keeps_the_sliding_momentum_and_no_slip_brakes_it(ti_cpu):
    kept_free = _sliding_layer("free")
    kept_no_slip = _sliding_layer("no_slip")
    print(f"x-momentum kept after 40 steps: free slip {kept_free:.8f}, no slip {kept_no_slip:.6f}")
    assert kept_free == pytest.approx(1.0, abs=1e-6)
    assert kept_no_slip < 0.9


def test_unknown_wall_slip_rejected():
    with pytest.raises(ValueError, match="wall_slip"):
        SimParams(wall_slip="partial")
