"""Tests of the read-only measurements (taichi_isph/observers.py) on ideal lattice shapes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from taichi_isph import geometry as g
from taichi_isph import observers as o

THETAS = (30.0, 60.0, 90.0, 120.0, 150.0)


def _lattice_rings(x: np.ndarray, dx: float) -> tuple[np.ndarray, np.ndarray]:
    """(missing an axis neighbour, missing any neighbour within dx*sqrt(2)) for a lattice set."""
    tree = cKDTree(x)
    n_axis = tree.query_ball_point(x, 1.001 * dx, return_length=True) - 1
    n_diag = tree.query_ball_point(x, 1.001 * math.sqrt(2.0) * dx, return_length=True) - 1
    dim = x.shape[1]
    full_diag = 8 if dim == 2 else 18  # 2D: 3x3 block; 3D: face + edge neighbours
    return n_axis < 2 * dim, n_diag < full_diag


def _segment(R0: float, theta: float, dim: int = 2) -> tuple[np.ndarray, float]:
    """Ideal lattice-filled segment/cap of the area/volume of a half disc/hemisphere of radius R0."""
    half = math.pi * R0**2 / 2.0 if dim == 2 else 2.0 / 3.0 * math.pi * R0**3
    R = g.cap_radius_for_area(half, theta, dim)
    return g.cap(np.zeros(dim), R, theta, 1.0, up_axis=dim - 1), R


# ---------------------------------------------------------------------------------------------
# free surface
# ---------------------------------------------------------------------------------------------
def test_free_surface_is_exactly_the_ring_of_a_lattice_disc():
    x = g.ball((0.0, 0.0), 20.0, 1.0)
    surf = o.free_surface(x, 1.0)
    ring, _ = _lattice_rings(x, 1.0)
    assert ring.sum() > 100
    np.testing.assert_array_equal(surf, ring)
    # and nothing inside: every flagged particle is within a spacing of the outermost radius
    r = np.linalg.norm(x[surf], axis=1)
    assert r.min() > 20.0 - 1.5


@pytest.mark.parametrize("dim, radii", [(2, (4.3, 7.7, 10.0, 13.1, 29.6)), (3, (5.3, 8.0, 10.7))])
def test_free_surface_bounded_by_lattice_rings(dim, radii):
    """Flags every particle that misses an axis neighbour, none with all near neighbours."""
    for radius in radii:
        x = g.ball(np.zeros(dim), radius, 1.0)
        surf = o.free_surface(x, 1.0)
        ring_axis, ring_diag = _lattice_rings(x, 1.0)
        assert np.all(surf[ring_axis]), radius
        assert not np.any(surf[~ring_diag]), radius


def test_free_surface_with_support_ignores_the_wall_side():
    liquid = g.lattice_box((0.0, 0.0), (30.0, 10.0), 1.0)
    wall = g.box_walls((0.0, 0.0), (30.0, 10.0), 1.0, 3, sides=("-x", "+x", "-y"))
    surf = o.free_surface(liquid, 1.0, support=wall)
    np.testing.assert_array_equal(surf, liquid[:, 1] == 9.5)  # only the top row
    alone = o.free_surface(liquid, 1.0)
    assert np.all(alone[liquid[:, 1] == 0.5])  # without the wall the bottom is a surface too


def test_position_divergence_full_support_value():
    x = g.lattice_box((0.0, 0.0), (20.0, 20.0), 1.0)
    div = o.position_divergence(x, 1.0)
    centre = np.all(np.abs(x - 10.0) < 3.0, axis=1)
    np.testing.assert_allclose(div[centre], 2.0, atol=0.01)


# ---------------------------------------------------------------------------------------------
# circle fit
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("arc_deg", [360.0, 120.0])
def test_circle_fit_recovers_noisy_circle(arc_deg):
    rng = np.random.default_rng(7)
    c, R = np.array([3.0, -2.0]), 5.0
    phi = rng.uniform(0.0, math.radians(arc_deg), 4000)
    p = c + R * np.column_stack([np.cos(phi), np.sin(phi)]) + rng.normal(0.0, 0.005 * R, (4000, 2))
    cf, rf = o.circle_fit(p)
    assert abs(rf - R) / R < 1e-3
    assert np.linalg.norm(cf - c) / R < 1e-3


def test_circle_fit_sphere_and_exact_points():
    rng = np.random.default_rng(3)
    c, R = np.array([1.0, 2.0, -3.0]), 2.5
    u = rng.normal(size=(3000, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    cf, rf = o.circle_fit(c + R * u + rng.normal(0.0, 0.005 * R, u.shape))
    assert abs(rf - R) / R < 1e-3 and np.linalg.norm(cf - c) / R < 1e-3
    cf, rf = o.circle_fit(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]) * 1e-3 + 7.0)
    np.testing.assert_allclose(cf, [7.0, 7.0], atol=1e-12)
    assert rf == pytest.approx(1e-3, rel=1e-9)
    with pytest.raises(ValueError, match="line"):
        o.circle_fit(np.column_stack([np.arange(5.0), 2.0 * np.arange(5.0)]))


# ---------------------------------------------------------------------------------------------
# contact angles on ideal segments (physics.md §10)
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("theta", THETAS)
def test_circle_and_cap_angles_on_ideal_segments(theta):
    x, _ = _segment(20.0, theta)
    assert o.contact_angle_circle(x, 0.0, 1.0) == pytest.approx(theta, abs=4.0)
    cap = o.contact_angle_cap(x, 0.0, 1.0)
    assert cap["theta_deg"] == pytest.approx(theta, abs=4.0)


def _ideal_bridge(theta: float, gap: int = 20, length: int = 60, shift: float = 0.0) -> np.ndarray:
    """Lattice-filled bridge between plates y = 0 and y = gap (dx = 1) with circular menisci at θ whose
    contact points lie at x = ±(length/2 + shift)."""
    H = float(gap)
    x = g.lattice_box((-length / 2 - H - 1, 0.0), (length / 2 + H + 1, H), 1.0)
    keep = np.ones(len(x), bool)
    for side in (-1.0, 1.0):
        xs = side * x[:, 0]  # mirror the left meniscus onto the right
        edge = length / 2 + shift
        if abs(theta - 90.0) < 1e-9:
            keep &= xs < edge
            continue
        R = 0.5 * H / abs(math.cos(math.radians(theta)))
        off = math.sqrt(R * R - 0.25 * H * H)
        inside = (xs - (edge + (off if theta < 90 else -off))) ** 2 + (x[:, 1] - 0.5 * H) ** 2 < R * R
        if theta < 90:  # concave: liquid left of the arc, outside its circle
            keep &= (xs < edge + off) & ~inside
        else:           # convex: liquid inside the circle or left of its centre
            keep &= inside | (xs < edge - off)
    return x[keep]


@pytest.mark.parametrize("theta", THETAS)
def test_contact_angle_bridge_on_ideal_menisci(theta):
    """Gap 30 dx (the wetting calibration's). A lattice staircase resolves the arc's sag (6–9 dx at
    30°/150°) only to ±dx/2 per row, and on a lattice those errors are correlated: one position of the
    arc reads 21–32° for 30°. Over 8 sub-spacing positions the mean is unbiased (measured 29.6 / 59.6 /
    90.0 / 120.4 / 150.4°): disordered particles in a run sample the positions the same way."""
    readings = []
    for shift in np.arange(8) / 8.0:
        x = _ideal_bridge(theta, gap=30, length=90, shift=shift)
        left, right = o.contact_angle_bridge(x, (0.0, 30.0), 1.0)
        assert left == pytest.approx(right, abs=1e-9)  # mirror images
        assert abs(left - theta) < 10.0, (theta, shift, left)
        readings.append(left)
    assert abs(np.mean(readings) - theta) < 1.5, (theta, readings)
    dx = 1e-5  # scale-free: the same shape in metres reads the same angle
    assert o.contact_angle_bridge(x * dx, (0.0, 30 * dx), dx)[1] == pytest.approx(right, abs=1e-6)


def test_regression_bias_table(capsys):
    """The paper's six-particle regression on ideal segments: record the bias, bound it by 25°.

    physics.md §10 reports 24/43/68/103/110° (R0 = 10 dx) and 27/58/77/110/131° (R0 = 20 dx).
    """
    rows = []
    for R0 in (10.0, 20.0):
        for theta in THETAS:
            x, R = _segment(R0, theta)
            left, right = o.contact_angle_regression(x, 0.0, 1.0)
            assert left == pytest.approx(right, abs=1e-9)  # mirror-symmetric shape
            circ = o.contact_angle_circle(x, 0.0, 1.0)
            cap = o.contact_angle_cap(x, 0.0, 1.0)["theta_deg"]
            rows.append((R0, theta, R, left, circ, cap))
            if R0 == 20.0:
                assert abs(left - theta) < 25.0
    with capsys.disabled():
        print("\nideal lattice segments (area of a half disc of radius R0), angles in degrees")
        print(f"{'R0/dx':>6} {'theta0':>7} {'R/dx':>6} {'regr6':>7} {'circle':>7} {'cap':>7}")
        for R0, theta, R, reg, circ, cap in rows:
            print(f"{R0:6.0f} {theta:7.0f} {R:6.2f} {reg:7.1f} {circ:7.1f} {cap:7.1f}")


def test_contact_angles_3d_hemisphere():
    x, _ = _segment(10.0, 90.0, dim=3)
    left, right = o.contact_angle_regression(x, 0.0, 1.0, up_axis=2)
    assert left == pytest.approx(right, abs=1e-9)
    assert abs(left - 90.0) < 25.0
    assert o.contact_angle_circle(x, 0.0, 1.0, up_axis=2) == pytest.approx(90.0, abs=2.0)
    cap = o.contact_angle_cap(x, 0.0, 1.0, up_axis=2)
    assert cap["theta_deg"] == pytest.approx(90.0, abs=2.0)
    assert cap["height"] == pytest.approx(10.0, abs=1.0)


def test_contact_angle_cap_rectangle_and_shifted_substrate():
    # a half-spacing-corrected rectangle 2a x H: tan(theta/2) = H/a exactly
    x = g.lattice_box((-10.0, 3.0), (10.0, 13.0), 1.0)
    cap = o.contact_angle_cap(x, 3.0, 1.0)
    assert cap["base_half_width"] == pytest.approx(10.0)
    assert cap["height"] == pytest.approx(10.0)
    assert cap["theta_deg"] == pytest.approx(90.0)
    seg, _ = _segment(20.0, 60.0)
    shifted = seg + np.array([4.0, 7.0])
    assert o.contact_angle_circle(shifted, 7.0, 1.0) == pytest.approx(
        o.contact_angle_circle(seg, 0.0, 1.0), abs=1e-6
    )


def test_contact_angle_regression_sides_are_distinguished():
    # an asymmetric lattice trapezoid: vertical left edge (90°), 45° staircase on the right
    x = g.lattice_box((0.0, 0.0), (40.0, 12.0), 1.0)
    x = x[x[:, 0] < 40.0 - x[:, 1]]
    left, right = o.contact_angle_regression(x, 0.0, 1.0)
    assert left == pytest.approx(90.0, abs=1e-6)
    assert right == pytest.approx(45.0, abs=5.0)


# ---------------------------------------------------------------------------------------------
# clusters, shape, heights
# ---------------------------------------------------------------------------------------------
def test_clusters_two_discs():
    a = g.ball((0.0, 0.0), 8.0, 1.0)
    b = g.ball((25.0, 0.0), 5.0, 1.0)
    labels = o.clusters(np.vstack([b, a]), link_radius=1.5)
    assert np.unique(labels).size == 2
    assert np.all(labels[: len(b)] == 1) and np.all(labels[len(b) :] == 0)  # 0 is the largest
    touching = g.ball((15.0, 0.0), 8.0, 1.0)
    assert np.unique(o.clusters(np.vstack([a, touching]), 1.5)).size == 1
    assert o.clusters(np.empty((0, 2)), 1.5).size == 0


def test_deformation_sign_and_value():
    ell = g.ellipsoid((0.0, 0.0), (22.0, 20.0), 1.0)  # a/b = 1.1
    d = o.deformation(ell, axis=0)
    assert d > 0 and d == pytest.approx((1.21 - 1.0) / 2.21, abs=0.01)
    assert o.deformation(g.ellipsoid((0.0, 0.0), (20.0, 22.0), 1.0), axis=0) < 0
    assert o.deformation(ell, axis=1) == pytest.approx(-d)
    assert abs(o.deformation(g.ball((0.0, 0.0), 20.0, 1.0))) < 1e-12
    ell3 = g.ellipsoid((0.0, 0.0, 0.0), (11.0, 10.0, 10.0), 1.0)
    assert o.deformation(ell3, axis=0) == pytest.approx(0.095, abs=0.02)
    assert o.deformation(ell3, axis=1) < 0


def test_zero_crossings_and_period_of_a_damped_cosine():
    """A damped cosine sampled coarsely: the interpolated crossings are within the sampling's second-order
    error of the exact (k + ½)T/2, and the period is T; a sample at exactly zero counts once."""
    T = 0.37
    t = np.arange(0.0, 3.0, 0.013)
    d = np.exp(-t) * np.cos(2 * np.pi * t / T)
    c = o.zero_crossings(t, d)
    exact = (np.arange(len(c)) + 0.5) * T / 2
    assert len(c) == int(3.0 / (T / 2) + 0.5) and np.abs(c - exact).max() < 2e-4
    assert o.oscillation_period(t, d) == pytest.approx(T, rel=1e-4)
    assert list(o.zero_crossings([0, 1, 2, 3], [1.0, 0.0, -1.0, -2.0])) == [1.0]
    assert math.isnan(o.oscillation_period([0, 1, 2], [1.0, -1.0, -2.0]))
    with pytest.raises(ValueError, match="equal length"):
        o.zero_crossings([0, 1], [1.0])


def test_surface_radius_stats_roundness():
    mean, std = o.surface_radius_stats(g.ball((1.0, 1.0), 20.0, 1.0), 1.0)
    assert mean == pytest.approx(19.5, abs=0.5) and std / mean < 0.02
    square = g.lattice_box((0.0, 0.0), (36.0, 36.0), 1.0)
    mean_s, std_s = o.surface_radius_stats(square, 1.0)
    assert std_s / mean_s > 0.05


def test_liquid_height_mean_of_rectangle_is_exact():
    dx = 0.1
    rect = g.lattice_box((0.0, 0.0), (2.0, 3.0), dx)
    assert o.liquid_height_mean(rect, 0.5, 1.5, dx, 0.0) == pytest.approx(3.0, rel=1e-12)
    assert o.liquid_height_mean(rect, 0.5, 1.5, dx, 1.0) == pytest.approx(2.0, rel=1e-12)
    assert o.liquid_height_mean(rect, 0.5, 1.5, dx, 1.05) == pytest.approx(1.95, rel=1e-12)  # mid-row
    # a column with a stepped top: mean height = area / width
    col = rect[rect[:, 1] < 1.0 + (rect[:, 0] > 1.0)]
    assert o.liquid_height_mean(col, 0.5, 1.5, dx, 0.0) == pytest.approx(1.5, rel=1e-12)
    box3 = g.lattice_box((0.0, 0.0, 0.0), (1.0, 2.0, 0.5), dx)
    assert o.liquid_height_mean(box3, 0.0, 1.0, dx, 0.5) == pytest.approx(1.5, rel=1e-12)


def test_interface_height_reads_the_top():
    dx = 0.1
    rect = g.lattice_box((0.0, 0.0), (2.0, 3.0), dx)
    assert o.interface_height(rect, (0.5, 1.5), dx=dx) == pytest.approx(3.0)
    assert o.interface_height(rect, (0.5, 1.5)) == pytest.approx(3.0)  # dx estimated
    stepped = rect[rect[:, 1] < 1.0 + (rect[:, 0] > 1.0)]
    assert o.interface_height(stepped, (0.5, 1.5), dx=dx) == pytest.approx(1.5)
    assert o.interface_height(stepped, (1.0, 2.0), dx=dx) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="x_range"):
        o.interface_height(rect, (1.0, 1.0), dx=dx)


def test_cluster_contacts_finds_bridges_satellites_and_leaks():
    dx, R = 1.0, 5.0
    centres = np.array([[0.0, 0.0], [14.0, 0.0]])
    bridge = np.array([[x, 0.0] for x in np.arange(5.5, 9.0, 1.0)])   # from grain 0's surface to grain 1's
    satellite = np.array([[7.0, 10.0], [8.0, 10.0]])                    # touches neither grain
    leak = np.array([[-30.0, 0.0], [0.0, 2.0]])                         # far away / inside grain 0
    x = np.vstack([bridge, satellite, leak])
    lab, size, touches, inside = o.cluster_contacts(x, 1.5 * dx, centres, R, 2.0 * dx)
    b, s = lab[0], lab[len(bridge)]
    assert size[b] == len(bridge) and size[s] == 2
    assert touches[:, b].tolist() == [True, True]           # a bridge touches both
    assert touches[:, s].tolist() == [False, False]         # a satellite touches none
    assert touches.shape == (2, int(lab.max()) + 1)
    assert inside == 1


def test_modified_young_fit_recovers_a_line_tension():
    """Drops generated by cos θ = cos θ∞ − τ/(σ a) give back θ∞ and τ/σ; a single radius is refused."""
    a = np.array([100.0, 140.0, 200.0, 260.0])
    theta = np.degrees(np.arccos(np.cos(np.radians(58.0)) + 9.0 / a))  # τ/σ = −9
    fit = o.modified_young_fit(a, theta)
    assert fit["theta_inf_deg"] == pytest.approx(58.0, abs=1e-9)
    assert fit["tau_over_sigma"] == pytest.approx(-9.0, rel=1e-9)
    assert fit["rms_residual_deg"] < 1e-9
    noisy = o.modified_young_fit(a, theta + np.array([0.3, -0.3, 0.3, -0.3]))
    assert noisy["rms_residual_deg"] > 0.1
    with pytest.raises(ValueError, match="base_radius"):
        o.modified_young_fit([100.0, 100.0], [50.0, 51.0])


def test_pressure_angle_fit_and_the_plate_bridge_it_predicts():
    """Runs generated by cos θ = cos θ_p0 + k p give back θ_p0 and k; the bridge angle solves the bridge's own
    pressure −2 cos θ/gap on that line; caps' Laplace pressure is (d − 1) sin θ / a."""
    assert o.cap_laplace_pressure(10.0, 90.0, 3) == pytest.approx(0.2)
    assert o.cap_laplace_pressure([20.0], [30.0], 2) == pytest.approx([0.025])
    with pytest.raises(ValueError, match="dim"):
        o.cap_laplace_pressure(10.0, 90.0, 4)
    p = np.array([0.02, 0.05, 0.09])
    theta = np.degrees(np.arccos(np.cos(np.radians(40.0)) + 0.5 * p))
    fit = o.pressure_angle_fit(p, theta)
    assert fit["theta_p0_deg"] == pytest.approx(40.0, abs=1e-9)
    assert fit["slope"] == pytest.approx(0.5, rel=1e-9)
    assert fit["rms_residual_deg"] < 1e-9
    assert o.pressure_angle_fit(p, theta + [0.4, -0.4, 0.4])["rms_residual_deg"] > 0.1
    with pytest.raises(ValueError, match="pressure"):
        o.pressure_angle_fit([0.1, 0.1], [50.0, 51.0])
    bridge = o.plate_bridge_angle(40.0, 0.5, 20.0)
    c = math.cos(math.radians(bridge))
    assert c == pytest.approx(math.cos(math.radians(40.0)) + 0.5 * (-2.0 * c / 20.0), abs=1e-12)
    assert bridge > 40.0  # a wetting bridge is under suction: it wets less than the zero-pressure line
    assert o.plate_bridge_angle(40.0, 0.0, 20.0) == pytest.approx(40.0)
    with pytest.raises(ValueError, match="gap"):
        o.plate_bridge_angle(40.0, 0.5, 0.0)


def test_drop_size_tool_groups_runs_and_fits_both_readings(tmp_path, capsys):
    """tools/drop_size.py: runs of one θ0 at several radii get the pressure line (2D and 3D) with the map's plate
    bridge, and in 3D the line tension; a lone radius is listed unfitted."""
    import json

    from conftest import load_tool

    tool = load_tool("drop_size")
    base = {"profile": "smooth", "wetting": "calibrated", "wall_pressure": "solved", "start": "auto",
            "adhesion_ratio": None, "dx": 1e-5}
    runs = [(3, 60.0, 10, 128.0), (3, 60.0, 20, 258.0), (3, 90.0, 14, 140.0), (2, 60.0, 14, 190.0),
            (2, 60.0, 20, 280.0)]
    for k, (dim, theta0, r0, a) in enumerate(runs):
        theta = math.degrees(math.acos(math.cos(math.radians(theta0 - 3.0)) + 8.0 / a))
        d = {"run": {"case": "contact_angle"}, "ok": True,
             "params": {**base, "dim": dim, "theta0": theta0, "radius_dx": r0},
             "measured": {"base_half_width_um": a, "theta_fit": theta, "theta_cap": theta + 1.0,
                          "theta_fit_drift": 0.0}}
        (tmp_path / str(k)).mkdir()
        (tmp_path / str(k) / "run_result.json").write_text(json.dumps(d))
    wide, narrow = ({"theta_measured": t, "geometry": f"3D plate bridge, gap {g} dx"}
                    for t, g in ((20.0, 30), (70.0, 20)))
    maps = [{"dim": 3, "profile": "smooth", "points": [wide, narrow]},
            {"dim": 2, "profile": "smooth", "wall_pressure": "local",
             "points": [{"theta_measured": 50.0, "geometry": "plate bridge, gap 30 dx"}]}]
    gaps = tool.map_gaps({"wetting": maps})
    assert gaps == {(3, "smooth", "solved"): [(20.0, 30), (70.0, 20)], (2, "smooth", "local"): [(50.0, 30)]}
    assert [tool.bridge_gap(gaps[(3, "smooth", "solved")], t) for t in (30.0, 60.0, 90.0)] == [30, 20, 20]
    assert tool.main([str(tmp_path), "--json", str(tmp_path / "rows.json")]) == 0
    rows = json.loads((tmp_path / "rows.json").read_text())
    assert [(r["dim"], r["theta0"], r["radius_dx"]) for r in rows] == [(2, 60.0, [14, 20]), (3, 60.0, [10, 20]),
                                                                       (3, 90.0, [14])]
    line = rows[1]["fit"]["line_tension"]
    assert line["theta_inf_deg"] == pytest.approx(57.0, abs=1e-9)
    assert line["tau_over_sigma_dx"] == pytest.approx(-0.8, rel=1e-9)  # −8 μm at dx = 10 μm
    for r in rows[:2]:
        fit = r["fit"]["pressure"]
        a_dx = np.array(r["a_um"]) / 10.0
        p = o.cap_laplace_pressure(a_dx, r["fit_deg"], r["dim"])
        c0, k = math.cos(math.radians(fit["theta_p0_deg"])), fit["slope_dx"]
        assert np.cos(np.radians(r["fit_deg"])) == pytest.approx(c0 + k * p, abs=1e-12)  # two runs: exact
        assert fit["bridge_deg"] == pytest.approx(o.plate_bridge_angle(fit["theta_p0_deg"], k, r["bridge_gap_dx"]))
    assert "line_tension" not in rows[0]["fit"] and "fit" not in rows[2]
    assert "57.0" in capsys.readouterr().out
    assert tool.main([str(tmp_path / "0" / "nothing")]) == 2
