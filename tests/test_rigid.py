"""Free rigid grains (taichi_isph.rigid, physics.md §7): conservation, dry restitution, buoyancy, added mass.

CPU, f64, small 2D systems (one 3D check of the quaternion rotation). Each test builds its own Simulation.
"""

import math

import numpy as np
import pytest

from taichi_isph import geometry, scenarios
from taichi_isph.params import SimParams
from taichi_isph.particles import BODY, LIQUID
from taichi_isph.rigid import Grain, Plane, RigidBodies, shell_thickness
from taichi_isph.simulation import Simulation

RHO_S = 2500.0  # glass grains [kg/m³]


def _simulation(params, bodies, liquid):
    xb, kb, bb = bodies.particles(params)
    x = np.vstack([liquid, xb])
    kind = np.r_[np.full(len(liquid), LIQUID), kb].astype(np.int32)
    body = np.r_[np.full(len(liquid), -1), bb].astype(np.int32)
    return Simulation(params, x, kind, body=body, bodies=bodies)


def _totals(sim):
    """Total linear momentum and angular momentum about the origin (z) of liquid + grains."""
    s = sim.state()
    liq = s["kind"] == LIQUID
    x, v, m = s["x"][liq], s["v"][liq], sim.params.mass
    p_b, l_b = sim.bodies.momentum()
    return m * v.sum(axis=0) + p_b, m * np.sum(x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]) + l_b[0]


def _liquid_trapezoid_torque(sim):
    """Angular momentum the liquid's trapezoidal advection x += Δt (u^n + u^{n+1})/2 adds in one step even with
    central forces: (Δt/2) Σ m u^n × u^{n+1} (symplectic Euler would add none). A property of the liquid's
    time integrator, not of the coupling; subtracted so that the test sees the forces alone."""
    n = sim.n
    liq = sim.particles.kind.to_numpy()[:n] == LIQUID
    u0, u1 = sim.particles.v0.to_numpy()[:n][liq], sim.particles.v.to_numpy()[:n][liq]
    return 0.5 * sim.dt * sim.params.mass * np.sum(u0[:, 0] * u1[:, 1] - u0[:, 1] * u1[:, 0])


@pytest.mark.parametrize("viscosity,steps", [("monaghan", 600), ("morris", 400)])
def test_wet_collision_conserves_momentum(ti_cpu, viscosity, steps):
    """Two glass discs and a liquid drop, no gravity: the moving, spinning disc drives the drop into the other
    disc, then hits it (DEM contact). Liquid + grains conserve linear momentum to 1e-10 relative; with the
    central (Monaghan) viscosity also angular momentum about the origin, once the liquid integrator's own
    trapezoidal term is accounted for. Morris viscosity (the default, paper eq. 2) is not central, so it is
    checked for linear momentum only."""
    dx = 1e-5
    params = SimParams(dim=2, dx=dx, profile="cosine", viscosity=viscosity, theta_deg=60.0, wetting="young",
                       gravity=(0.0, 0.0), domain_lo=(0.0, 0.0), domain_hi=(70 * dx, 70 * dx))
    grains = [Grain((20 * dx, 30 * dx), 8 * dx, RHO_S, velocity=(1.0, 0.0), omega=2e4),
              Grain((50 * dx, 34 * dx), 8 * dx, RHO_S)]  # off-centre: the collision is oblique
    bodies = RigidBodies(grains, restitution=1.0, approach_speed=1.0)
    sim = _simulation(params, bodies, geometry.ball((35 * dx, 32 * dx), 5 * dx, dx))
    p0, l0 = _totals(sim)
    trapezoid, contact, speed = 0.0, 0.0, 0.0
    dp_max, dl_max = 0.0, 0.0
    for _ in range(steps):
        sim.step()
        trapezoid += _liquid_trapezoid_torque(sim)
        contact = max(contact, float(np.abs(bodies.state()["impulse_contact"]).max()))
        speed = max(speed, float(np.linalg.norm(bodies.state()["u"], axis=1).max()))
        p, lz = _totals(sim)
        dp_max = max(dp_max, float(np.abs(p - p0).max() / np.linalg.norm(p0)))
        dl_max = max(dl_max, abs(lz - l0 - trapezoid) / abs(l0))
    s = bodies.state()
    print(f"{viscosity}: max |ΔP|/|P0| = {dp_max:.2e}, max |ΔL − trapezoid|/|L0| = {dl_max:.2e}, "
          f"trapezoid term {trapezoid / abs(l0):.2e}, contact impulse {contact:.2e} N s/m, max grain speed {speed:.2f} "
          f"m/s, u = {s['u'][:, 0]}, "
          f"ω = {s['omega'][:, 0]}")
    assert speed < 1.5, "a grain outran the initial 1 m/s: the coupling went unstable (momentum can still balance)"
    assert contact > 0.0, "the grains never touched: the test must cover a DEM contact"
    assert s["u"][1, 0] > 0.3  # the struck grain got a good share of the momentum
    assert dp_max < 1e-10
    if viscosity == "monaghan":
        assert dl_max < 1e-10
        assert abs(s["omega"][1, 0]) > 10.0  # the liquid transmitted torque: the check is not vacuous


def _dry(params, grains, planes=(), e=1.0, approach=1.0):
    bodies = RigidBodies(grains, restitution=e, approach_speed=approach, planes=planes)
    far = np.asarray(params.domain_hi) - 6 * params.dx
    return _simulation(params, bodies, geometry.ball(far, 3 * params.dx, params.dx))


@pytest.mark.parametrize("e", [0.8, 1.0])
def test_dry_head_on_collision_returns_the_set_restitution(ti_cpu, e):
    """Head-on collision of two unequal dry discs: the relative normal velocity after/before is e within 1 %."""
    dx = 1e-5
    params = SimParams(dim=2, dx=dx, profile="cosine", gravity=(0.0, 0.0), domain_hi=(60 * dx, 60 * dx))
    grains = [Grain((15 * dx, 25 * dx), 8 * dx, RHO_S, velocity=(1.0, 0.0)),
              Grain((32 * dx, 25 * dx), 6 * dx, 1.5 * RHO_S, velocity=(-0.4, 0.0))]
    sim = _dry(params, grains, e=e, approach=1.4)
    u0 = sim.bodies.state()["u"][:, 0].copy()
    gap_time = (17 - 14) * dx / 1.4
    sim.run(3 * gap_time, progress=False)
    s = sim.bodies.state()
    e_meas = -(s["u"][0, 0] - s["u"][1, 0]) / (u0[0] - u0[1])
    p0, p1 = (s["mass"] * u0).sum(), (s["mass"] * s["u"][:, 0]).sum()
    print(f"e set {e}, measured {e_meas:.5f}; contact time {sim.bodies.contact_time:.2e} s, dt {sim.dt:.2e} s, "
          f"{sim.bodies.substeps} sub-steps")
    assert sim.bodies.substeps > 1  # the contact lasts only a few fluid steps: sub-cycled
    assert e_meas == pytest.approx(e, rel=0.01)
    assert p1 == pytest.approx(p0, rel=1e-12)
    assert s["x"][1, 0] - s["x"][0, 0] > 14 * dx  # separated again


def test_dry_grain_bounces_off_a_plane(ti_cpu):
    """Grain–flat-wall contact: normal rebound speed e u₀ within 1 %; the tangential velocity is kept."""
    dx, e = 1e-5, 0.8
    params = SimParams(dim=2, dx=dx, profile="cosine", gravity=(0.0, 0.0), domain_hi=(60 * dx, 60 * dx))
    grain = Grain((25 * dx, 15 * dx), 8 * dx, RHO_S, velocity=(0.3, -1.0))
    sim = _dry(params, [grain], planes=[Plane((0.0, 5 * dx), (0.0, 1.0))], e=e)
    sim.run(3 * 2 * dx / 1.0, progress=False)
    u = sim.bodies.state()["u"][0]
    print(f"rebound {u[1]:.5f} m/s for e u0 = {e:.5f} m/s, tangential {u[0]:.5f}")
    assert u[1] == pytest.approx(e * 1.0, rel=0.01)
    assert u[0] == pytest.approx(0.3, rel=1e-12)


def test_3d_spinning_collision_keeps_grains_rigid(ti_cpu):
    """3D: two spinning dry spheres collide head-on along an oblique line. Normal restitution e within 1 %,
    spins unchanged (frictionless contact), and the shell particles stay rigid under the quaternion
    rotation: |x_k − x_B| preserved and velocity U + ω × (x_k − x_B)."""
    dx, e = 1e-5, 0.8
    params = SimParams(dim=3, dx=dx, profile="cosine", gravity=(0.0, 0.0, 0.0), domain_lo=(0.0,) * 3,
                       domain_hi=(40 * dx,) * 3, periodic=(False,) * 3)
    n = np.array([8.0, 3.0, 2.0]) / math.sqrt(77.0)
    c1 = np.array([10.0, 15.0, 15.0]) * dx
    c2 = c1 + 10.5 * dx * n  # gap 2.5 dx
    w0 = np.array([[3e4, -1e4, 2e4], [0.0, 1.5e4, 0.0]])
    grains = [Grain(tuple(c1), 4 * dx, RHO_S, velocity=tuple(1.0 * n), omega=w0[0]),
              Grain(tuple(c2), 4 * dx, RHO_S, omega=w0[1])]
    sim = _dry(params, grains, e=e)
    st0 = sim.state()
    solid = st0["kind"] == BODY
    body = st0["body"][solid]
    r_before = np.linalg.norm(st0["x"][solid] - np.array([c1, c2])[body], axis=1)
    sim.run(3 * 2.5 * dx / 1.0, progress=False)
    s, st = sim.bodies.state(), sim.state()
    r = st["x"][solid] - s["x"][body]
    rigid_v = s["u"][body] + np.cross(s["omega"][body], r)
    e_meas = -(s["u"][0] - s["u"][1]) @ n / 1.0
    dr = np.abs(np.linalg.norm(r, axis=1) - r_before).max()
    print(f"3D: e measured {e_meas:.5f}; max change of |x_k − x_B| {dr / dx:.2e} dx; "
          f"rotation angle of grain 0 {np.degrees(2 * np.arccos(min(1.0, abs(s['quat'][0, 0])))):.2f}°")
    assert np.linalg.norm(s["u"][1]) > 0.5  # they did collide
    assert np.allclose(s["omega"], w0, rtol=0, atol=1e-9)
    assert dr < 1e-9 * dx
    assert np.abs(st["v"][solid] - rigid_v).max() < 1e-12
    assert e_meas == pytest.approx(e, rel=0.01)


def test_shell_thickness_and_inputs():
    params = SimParams(dim=2, dx=1e-5)  # smooth profile: r_c = 6 dx, h = 2 dx
    assert shell_thickness(params) == pytest.approx(6e-5)
    with pytest.raises(ValueError, match="restitution"):
        RigidBodies([Grain((0.0, 0.0), 1e-4, RHO_S)], restitution=0.0)
    with pytest.raises(ValueError, match="omega"):
        Grain((0.0, 0.0, 0.0), 1e-4, RHO_S, omega=1.0)
    with pytest.raises(ValueError, match="density"):
        Grain((0.0, 0.0), 1e-4, -1.0)


def _release(sim, settle_steps, t_run=None, run_steps=None):
    """Hold the grain while the tank settles, then release it; return (t, y − y0) after release."""
    b = sim.bodies
    b.set_fixed(0, True)
    for _ in range(settle_steps):
        sim.step()
    b.set_fixed(0, False)
    t0, y0 = sim.t, b.state()["x"][0, 1]
    ts, ys = [0.0], [0.0]
    while (t_run is not None and sim.t - t0 < t_run) or (run_steps is not None and len(ts) <= run_steps):
        sim.step()
        ts.append(sim.t - t0)
        ys.append(b.state()["x"][0, 1] - y0)
    return np.array(ts), np.array(ys)


def test_neutrally_buoyant_grain_stays_put(ti_cpu):
    """A disc of the liquid's density in a quiescent 2D tank (40 × 40 dx, R = 9 dx), released after the tank
    settled for ≈ √(D/g) (100 steps, the grain held), drifts < 2 % of its radius over the tank's rise time
    √(2D/g) (the free-fall time over the depth D: a grain of twice the density sinks ≈ D/3 in it)."""
    sim = scenarios.immersed_grain(1000.0, radius_dx=9, width_dx=40, depth_dx=40)
    depth, radius = 40 * sim.params.dx, 9 * sim.params.dx
    t, y = _release(sim, settle_steps=100, t_run=math.sqrt(2 * depth / 9.81))
    x_drift = abs(sim.bodies.state()["x"][0, 0] - 20 * sim.params.dx)
    print(f"neutral grain: max |Δy| = {np.abs(y).max() / radius:.4f} R, |Δx| = {x_drift / radius:.2e} R over "
          f"{t[-1]:.4f} s ({len(t) - 1} steps)")
    assert np.abs(y).max() < 0.02 * radius
    assert x_drift < 0.02 * radius


@pytest.mark.parametrize("wall_acceleration", [0.0, 1.0])
def test_heavy_grain_starts_with_the_added_mass_acceleration(ti_cpu, wall_acceleration):
    """A disc of twice the liquid's density released from rest in a settled tank (80 × 80 dx, R = 6 dx):
    initial acceleration g (ρs − ρl)/(ρs + C ρl) within 10 %, with the 2D added-mass coefficient of a
    cylinder, C = 1 (a sphere's in 3D is 1/2). Fitted over the first 30 steps (the grain moves ≈ 0.05 R).
    μ = 1e-5 Pa s: at 1e-3 the unsteady boundary layer √(νt) ≈ 0.1 R adds a history (Basset-type) force of
    the order of the added mass itself within those 4 ms (measured C = 1.36 instead of 1.26). The remaining
    gap is the tank's blockage (concentric-cylinder estimate (b² + R²)/(b² − R²) ≈ 1.05 for b = 40 dx) and
    the SPH boundary. With and without the lagged wall-acceleration term (rigid.py)."""
    rho_s, rho_l, g = 2000.0, 1000.0, 9.81
    sim = scenarios.immersed_grain(rho_s, radius_dx=6, width_dx=80, depth_dx=80, mu=1e-5,
                                   rigid_kw=dict(wall_acceleration=wall_acceleration))
    t, y = _release(sim, settle_steps=60, run_steps=30)
    a = 2 * np.polyfit(t, y, 2)[0]
    expected = -g * (rho_s - rho_l) / (rho_s + rho_l)
    c_eff = -g * (rho_s - rho_l) / a / rho_l - rho_s / rho_l
    print(f"wall_acceleration {wall_acceleration}: acceleration {a:.4f} m/s², expected {expected:.4f} m/s² "
          f"({a / expected - 1:+.2%}); effective added-mass coefficient {c_eff:.3f}")
    assert a == pytest.approx(expected, rel=0.10)
