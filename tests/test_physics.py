"""Engine physics against analytical references (physics.md §8, §10–11). CPU, f64."""

import math

import numpy as np
import pytest

from taichi_isph import observers, scenarios
from taichi_isph.particles import LIQUID
from taichi_isph.simulation import Observer

pytestmark = pytest.mark.slow
RHO, SIGMA = 1000.0, 0.072


def test_hydrostatic_column(ti_cpu):
    """2D column of 40 layers in a walled tank: bottom pressure = ρ g H within 2 %, surface steady."""
    dx, g, depth = 1e-4, 9.81, 40
    sim = scenarios.tank(width_dx=20, depth_dx=depth, dx=dx, gravity=g, sigma=0.0)
    liquid = sim.state()["kind"] == LIQUID
    top0 = sim.state()["x"][liquid, 1].max()
    sim.run(10 * math.sqrt(depth * dx / g), progress=False)
    s = sim.state()
    x, p = s["x"][liquid], s["p"][liquid]
    bottom = x[:, 1] < dx
    expected = RHO * g * (depth * dx - dx / 2)  # free surface (p = 0) half a spacing above the top row
    drift = (x[:, 1].max() - top0) / dx
    print(f"p_bottom = {p[bottom].mean():.3f} Pa, ρgH = {expected:.3f} Pa, drift = {drift:.3f} dx")
    assert p[bottom].mean() == pytest.approx(expected, rel=0.02)
    assert abs(x[:, 1].max() - top0) < 0.5 * dx
    assert np.abs(s["v"][liquid]).max() < 0.01 * math.sqrt(g * depth * dx)


def test_free_fall_accelerates_at_g(ti_cpu):
    """A free blob with surface tension: the centre of mass falls at g (all internal forces cancel)."""
    g = 9.81
    sim = scenarios.free_drop(2, radius_dx=8, shape="ellipse", eps=0.1, gravity=(0.0, -g))
    ts, ys = [], []
    sim.run(300 * 3.7e-7, [Observer(10 * 3.7e-7, lambda s: (ts.append(s.t),
                                                            ys.append(s.liquid_positions()[:, 1].mean())))],
            progress=False)
    coef = np.polyfit(np.array(ts), np.array(ys), 2)
    print(f"fitted acceleration {2 * coef[0]:.6f} m/s², g = {g}")
    assert -2 * coef[0] == pytest.approx(g, rel=0.01)


def _interior_density(sim, margin):
    s = sim.state()
    x = s["x"]
    r = np.linalg.norm(x - x.mean(axis=0), axis=1)
    return s["rho"][r < r.max() - margin].mean()


def test_static_drop_conserves_volume(ti_cpu):
    """Mean interior density of a static drop drifts by ≤ 0.2 % over 10 capillary times."""
    R = 12
    sim = scenarios.free_drop(2, radius_dx=R, mu=1e-3)
    tc = scenarios.capillary_time(RHO, SIGMA, R * sim.params.dx)
    margin = 2 * sim.params.h + sim.params.dx
    rho = []
    sim.run(10 * tc, [Observer(0.5 * tc, lambda s: rho.append(_interior_density(s, margin)) if s.steps else None)],
            progress=False)
    drift = (max(rho) - min(rho)) / rho[0]
    print(f"interior density {rho[0]:.3f} → {rho[-1]:.3f} kg/m³, max drift {100 * drift:.3f} %")
    assert drift <= 0.002


def test_square_drop_relaxes_to_circle(ti_cpu):
    """A 2D square drop of side 40 dx becomes round: std/mean of the surface radius ≤ 1 %."""
    sim = scenarios.free_drop(2, radius_dx=20, shape="square", mu=0.02)
    tc = scenarios.capillary_time(RHO, SIGMA, 20 * sim.params.dx)
    sim.run(3 * tc, progress=False)
    mean, std = observers.surface_radius_stats(sim.liquid_positions(), sim.params.dx)
    print(f"surface radius {mean / sim.params.dx:.2f} dx, std/mean = {std / mean:.4f}")
    assert std / mean <= 0.01


def test_elliptic_drop_oscillates_through_round(ti_cpu):
    """ε = 0.1 ellipse, R = 20 dx, water: the deformation changes sign at least twice (a liquid, not a solid)."""
    R = 20
    sim = scenarios.free_drop(2, radius_dx=R, shape="ellipse", eps=0.1, mu=1e-3)
    dx = sim.params.dx
    tc = scenarios.capillary_time(RHO, SIGMA, R * dx)
    ts, ds = [], []
    sim.run(5 * tc, [Observer(0.02 * tc, lambda s: (ts.append(s.t),
                                                    ds.append(observers.deformation(s.liquid_positions()))))],
            progress=False)
    ds = np.array(ds)
    crossings = observers.zero_crossings(ts, ds)
    period = observers.oscillation_period(ts, ds)
    rayleigh = scenarios.rayleigh_period(2, RHO, SIGMA, R * dx)
    print(f"sign changes {len(crossings)}, period {period / rayleigh:.3f} × Rayleigh, min deformation {ds.min():+.4f}")
    assert len(crossings) >= 2


_SESSILE_LOW_MU_XFAIL = pytest.mark.xfail(
    strict=True, reason="measured 24.4° ± 0.1° (2026-12-23, the walls' pressure share and its map, β = 0.913, the 2D "
    "σ calibrated over drops and bubbles; 23.6° with the drop-only σ of 2026-12-18), "
    "tolerance 30 ± 5°: at μ = 0.005 Pa s the drop overshoots and its line stays there (at 0.02 Pa s the same "
    "drop spreads monotonically; the ci contact-angle case, R0 = 20 dx, μ = 0.02, passes at 32.4° from the "
    "half-disc and 28.5° from the cap)")


@pytest.mark.parametrize("mu, t_caps", [pytest.param(0.005, 6.0, marks=_SESSILE_LOW_MU_XFAIL)], ids=["0.005"])
def test_sessile_drop_spreads_to_30_degrees(ti_cpu, mu, t_caps):
    """A half-disc (R = 32 dx) on a wall of θ0 = 30° spreads: circle-fit angle within 5° (the mean over the last
    quarter of the run). The wall's β comes from the engine's measured θ(β) map (wetting='calibrated', measured
    on plate bridges at μ = 0.02 Pa s, not on drops).

    Two viscosities were checked here. μ = 0.005 Pa s, run for 6 t_cap, is the test's first choice (2026-12-13).
    μ = 0.02 Pa s, the map's viscosity, added on 2026-12-18 after the wall share made the less viscous drop
    overshoot, read 31.7° at R = 32 dx and 10 t_cap (2026-12-23). Since 2026-12-25 that check is CI's
    ``contact_angle/smooth,theta0=30/theta_fit`` (the same half-disc start, R0 = 20 dx, 8 t_cap, ±5°: 32.4°), one
    run instead of two of the same physics (CI's 30 minutes); the pair shows how far the resting angle depends on
    how the line got there.

    History at μ = 0.005: with the earlier wall pressure (the extrapolated pairwise acceleration) and its map, 35.0°
    at R = 20 dx (12 dx = 2 r_c tall; 10 t_cap), 33.7° at R = 32 dx (19 dx tall), 29.7° on the calibration's
    bridges (30 dx tall); measured 2026-12-14, 34.4° on 2026-12-18. With the walls' pressure share (2026-12-18):
    23.6° at μ = 0.005; at μ = 0.02, 30.5° at 10 t_cap (docs/measurements.md). With the 2D σ calibrated over drops
    and bubbles (2026-12-23): 24.4° and 31.7°."""
    R = 32
    sim, level = scenarios.sessile_drop(30.0, radius_dx=R, start_theta_deg=90.0, mu=mu)
    dx = sim.params.dx
    tc = scenarios.capillary_time(RHO, SIGMA, R * dx)
    hist = []
    sim.run(t_caps * tc, [Observer(0.25 * tc, lambda s: hist.append(
        (s.t, observers.contact_angle_circle(s.liquid_positions(), level, dx),
         observers.contact_angle_cap(s.liquid_positions(), level, dx)["base_half_width"])))], progress=False)
    h = np.array(hist)
    last = h[h[:, 0] >= 0.75 * h[-1, 0]]
    theta = last[:, 1].mean()
    print(f"μ = {mu} Pa s: θ_fit = {theta:.2f}° ± {last[:, 1].std():.2f}°, "
          f"base half-width {h[0, 2] / dx:.1f} → {h[-1, 2] / dx:.1f} dx")
    assert abs(theta - 30.0) <= 5.0


def test_sessile_contact_line_moves(ti_cpu):
    """The contact line is not pinned at its start: a half-disc on a 60° wall widens its base by > 20 %."""
    sim, level = scenarios.sessile_drop(60.0, radius_dx=20, start_theta_deg=90.0, mu=0.005)
    dx = sim.params.dx
    a0 = observers.contact_angle_cap(sim.liquid_positions(), level, dx)["base_half_width"]
    sim.run(2 * scenarios.capillary_time(RHO, SIGMA, 20 * dx), progress=False)
    a1 = observers.contact_angle_cap(sim.liquid_positions(), level, dx)["base_half_width"]
    print(f"base half-width {a0 / dx:.1f} → {a1 / dx:.1f} dx")
    assert a1 > 1.2 * a0


def test_plate_bridge_3d_is_the_2d_bridge_extruded(ti_cpu):
    """The 3D plate bridge (the wetting map's geometry with 3D pair sums) is the 2D bridge repeated over 14 dx of
    periodic depth: the same liquid and wall rows, periodic along x and z, and the arc fit reads its rectangular
    start as 90° on both menisci, as in 2D."""
    from taichi_isph.particles import LIQUID

    sims = {d: scenarios.plate_bridge(60.0, gap_dx=12, dim=d) for d in (2, 3)}
    (s2, plates), (s3, plates3) = sims[2], sims[3]
    assert plates3 == plates and s3.params.periodic == (True, False, True)
    assert s3.params.domain_hi[2] == pytest.approx(14 * s3.params.dx)
    assert s3.n == 14 * s2.n
    k2, k3 = s2.state()["kind"], s3.state()["kind"]
    assert (k3 == LIQUID).sum() == 14 * (k2 == LIQUID).sum()
    x3 = s3.liquid_positions()
    for theta in observers.contact_angle_bridge(x3, plates3, s3.params.dx):
        assert theta == pytest.approx(90.0, abs=1e-6)
    with pytest.raises(ValueError, match="dim=4 not allowed"):
        scenarios.plate_bridge(60.0, dim=4)


@pytest.mark.parametrize("dt_safety", [1.0, 0.75])
@pytest.mark.parametrize(("theta", "beta"), [(90.0, 0.097), (150.0, None)])
def test_nonwetting_tall_bridge_is_stable(ti_cpu, dt_safety, theta, beta):
    """The fixed instability (docs/measurements.md): a 2D bridge 45 dx tall (110 dx long) between plates of
    β = 0.097 (the map's 150° until 2026-12-18; ≈ 175° with the walls' pressure share) and of the current map's
    150°. At density_relax 0.05 the default step collapsed at step 62 (|u|max 400 m/s) and 0.75 of it, the
    workaround the blow-up message names, ran; at 0.15 both run 150 steps with the liquid's speed bounded
    (|u|max ≈ 1 m/s from the initial rectangle's relaxation)."""
    sim, _ = scenarios.plate_bridge(theta, gap_dx=45, dt_safety=dt_safety, adhesion_ratio=beta)
    sim.run(1.0, max_steps=150, progress=False)
    print(f"|u|max = {sim.timestep.vmax:.3f} m/s, CG {sim.pressure.iterations}, Δt limit {sim.timestep.binding}")
    assert sim.steps == 150
    assert sim.timestep.vmax < 2.0
