"""Tests of the NumPy particle generators (taichi_isph/geometry.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from taichi_isph import geometry as g


def _same_set(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> bool:
    """True if the point sets a and b coincide (every point of each has a partner in the other)."""
    if a.shape != b.shape:
        return False
    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    return bool(da.max() < tol and db.max() < tol)


def _mirror(x: np.ndarray, center: np.ndarray, axis: int) -> np.ndarray:
    m = x.copy()
    m[:, axis] = 2.0 * center[axis] - m[:, axis]
    return m


# ---------------------------------------------------------------------------------------------
# lattice_box / wall_slab
# ---------------------------------------------------------------------------------------------
def test_lattice_box_counts_and_positions():
    x = g.lattice_box((0.0, 0.0), (1.0, 2.0), 0.1)  # 1/0.1 is not exactly 10 in binary
    assert x.shape == (200, 2) and x.dtype == np.float64
    np.testing.assert_allclose(x.min(axis=0), [0.05, 0.05])
    np.testing.assert_allclose(x.max(axis=0), [0.95, 1.95])
    x3 = g.lattice_box((0.0, -1.0, 2.0), (3.0, 1.0, 3.0), 0.5)
    assert x3.shape == (6 * 4 * 2, 3)
    # a box that is not a whole number of spacings keeps the centres that lie inside [lo, hi)
    assert g.lattice_box((0.0, 0.0), (1.04, 1.0), 0.1).shape == (100, 2)
    assert g.lattice_box((0.0, 0.0), (1.06, 1.0), 0.1).shape == (110, 2)
    assert _same_set(g.wall_slab((0, 0), (1, 1), 0.25), g.lattice_box((0, 0), (1, 1), 0.25))


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: g.lattice_box((0, 0), (1, 1), 0.0), "dx"),
        (lambda: g.lattice_box((0, 0), (1, 1), -1.0), "dx"),
        (lambda: g.lattice_box((0, 0), (-1, 1), 0.1), "hi"),
        (lambda: g.lattice_box((0, 0), (1, 1, 1), 0.1), "hi"),
        (lambda: g.ball((0.0,), 1.0, 0.1), "center"),
        (lambda: g.ball((0, 0), -1.0, 0.1), "radius"),
        (lambda: g.ellipsoid((0, 0), (1.0,), 0.1), "semi_axes"),
        (lambda: g.cap((0, 0), 1.0, 180.0, 0.1), "theta_deg"),
        (lambda: g.cap((0, 0), 1.0, 60.0, 0.1, up_axis=2), "up_axis"),
        (lambda: g.cap_area(1.0, 60.0, 4), "dim"),
        (lambda: g.box_walls((0, 0), (1, 1), 0.1, 0, ("-y",)), "n_layers"),
        (lambda: g.box_walls((0, 0), (1, 1), 0.1, 2, ("-z",)), "sides"),
        (lambda: g.spherical_shell((0, 0), 1.0, 2.0, 0.1), "thickness"),
        (lambda: g.remove_overlap(np.zeros((3, 2)), np.zeros((3, 2)), -1.0), "min_dist"),
    ],
)
def test_invalid_inputs_name_the_parameter(call, name):
    with pytest.raises(ValueError, match=name):
        call()


# ---------------------------------------------------------------------------------------------
# ball / ellipsoid / shell
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dim, radius, rel", [(2, 20.0, 0.01), (2, 7.3, 0.03), (3, 8.0, 0.02)])
def test_ball_count_and_mirror_symmetry(dim, radius, rel):
    c = np.array([0.3, -1.7, 2.2][:dim])
    x = g.ball(c, radius, 1.0)
    exact = math.pi * radius**2 if dim == 2 else 4.0 / 3.0 * math.pi * radius**3
    assert abs(x.shape[0] - exact) / exact < rel
    r = np.linalg.norm(x - c, axis=1)
    assert r.max() < radius and r.max() > radius - 1.0
    # centre between 2^dim particles: nearest particle at dx*sqrt(dim)/2
    assert r.min() == pytest.approx(0.5 * math.sqrt(dim))
    for a in range(dim):
        assert _same_set(x, _mirror(x, c, a))
    # on the lattice c + (i + 1/2) dx
    frac = (x - c) / 1.0 - 0.5
    np.testing.assert_allclose(frac, np.round(frac), atol=1e-9)


def test_ball_2d_count_at_r20_is_exact():
    # number of points (i+1/2, j+1/2) with |.| < 20: a fixed lattice count, 1264 (vs pi R^2 = 1256.6)
    assert g.ball((0.0, 0.0), 20.0, 1.0).shape == (1264, 2)


def test_ellipsoid_symmetric_and_reduces_to_ball():
    c = np.array([1.0, 2.0])
    e = g.ellipsoid(c, (11.0, 10.0), 1.0)
    assert abs(e.shape[0] - math.pi * 110.0) / (math.pi * 110.0) < 0.02
    assert np.all(((e - c) ** 2 / np.array([121.0, 100.0])).sum(axis=1) < 1.0)
    assert _same_set(e, _mirror(e, c, 0)) and _same_set(e, _mirror(e, c, 1))
    assert np.ptp(e[:, 0]) > np.ptp(e[:, 1])
    assert _same_set(g.ellipsoid(c, (6.0, 6.0), 0.5), g.ball(c, 6.0, 0.5))
    assert _same_set(g.ellipsoid((0, 0, 0), (4.0, 4.0, 4.0), 1.0), g.ball((0, 0, 0), 4.0, 1.0))


def test_spherical_shell_is_ball_difference_and_region():
    c = (0.0, 0.0, 0.0)
    shell = g.spherical_shell(c, 8.0, 3.0, 1.0)
    r = np.linalg.norm(shell, axis=1)
    assert r.min() >= 5.0 and r.max() < 8.0
    outer, inner = g.ball(c, 8.0, 1.0), g.ball(c, 5.0, 1.0)
    assert shell.shape[0] == outer.shape[0] - inner.shape[0]
    top = g.spherical_shell(c, 8.0, 3.0, 1.0, region=lambda p: p[:, 1] > 0)
    assert top.shape[0] == shell.shape[0] // 2 and np.all(top[:, 1] > 0)


# ---------------------------------------------------------------------------------------------
# caps
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("theta", [30.0, 60.0, 90.0, 120.0, 150.0])
def test_cap_formulas_are_consistent(dim, theta):
    R = 3.7
    area = g.cap_area(R, theta, dim)
    assert g.cap_radius_for_area(area, theta, dim) == pytest.approx(R, rel=1e-12)
    a, hgt = g.cap_base_half_width(R, theta), g.cap_height(R, theta)
    assert math.degrees(2.0 * math.atan2(hgt, a)) == pytest.approx(theta, rel=1e-12)


def test_cap_formulas_known_values():
    assert g.cap_area(2.0, 90.0, 2) == pytest.approx(math.pi * 2.0)  # half disc
    assert g.cap_area(2.0, 90.0, 3) == pytest.approx(2.0 / 3.0 * math.pi * 8.0)  # hemisphere
    assert g.cap_area(1.0, 179.9999, 2) == pytest.approx(math.pi, rel=1e-5)  # almost a full disc
    assert g.cap_height(1.0, 90.0) == pytest.approx(1.0)
    assert g.cap_base_half_width(2.0, 30.0) == pytest.approx(1.0)


@pytest.mark.parametrize("theta", [30.0, 60.0, 90.0, 120.0, 150.0])
def test_cap_2d_count_shape_and_symmetry(theta):
    base = np.array([5.0, 1.0])
    R = g.cap_radius_for_area(math.pi * 20.0**2 / 2.0, theta, 2)  # same area as a half disc R0 = 20
    x = g.cap(base, R, theta, 1.0)
    area = g.cap_area(R, theta, 2)
    assert abs(x.shape[0] - area) / area < 0.02
    assert x[:, 1].min() == pytest.approx(base[1] + 0.5)  # first layer half a spacing up
    centre = base - np.array([0.0, R * math.cos(math.radians(theta))])
    assert np.all(np.linalg.norm(x - centre, axis=1) < R)
    assert _same_set(x, _mirror(x, base, 0))
    assert x[:, 1].max() <= base[1] + g.cap_height(R, theta)
    # rows on base + (k + 1/2) dx
    k = x[:, 1] - base[1] - 0.5
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)


def test_cap_90_is_upper_half_of_ball_and_axes_permute():
    c = np.array([0.0, 0.0, 0.0])
    half = g.cap(c, 7.0, 90.0, 1.0, up_axis=2)
    b = g.ball(c, 7.0, 1.0)
    assert _same_set(half, b[b[:, 2] > 0])
    assert _same_set(g.cap(c, 7.0, 90.0, 1.0, up_axis=0)[:, [2, 1, 0]], half)
    vol = g.cap_area(7.0, 90.0, 3)
    assert abs(half.shape[0] - vol) / vol < 0.03


def test_cap_3d_count_and_symmetry():
    base = np.zeros(3)
    x = g.cap(base, 12.0, 60.0, 1.0, up_axis=1)
    vol = g.cap_area(12.0, 60.0, 3)
    assert abs(x.shape[0] - vol) / vol < 0.03
    assert _same_set(x, _mirror(x, base, 0)) and _same_set(x, _mirror(x, base, 2))
    assert x[:, 1].min() == pytest.approx(0.5)


# ---------------------------------------------------------------------------------------------
# walls
# ---------------------------------------------------------------------------------------------
def test_box_walls_floor_layers():
    lo, hi, dx = np.array([0.0, 0.0]), np.array([2.0, 1.0]), 0.1
    w = g.box_walls(lo, hi, dx, 3, sides=("-y",))
    assert w.shape == (20 * 3, 2)
    np.testing.assert_allclose(np.unique(np.round(w[:, 1], 9)), [-0.25, -0.15, -0.05])
    np.testing.assert_allclose(np.unique(np.round(w[:, 0], 9)), g.lattice_box((0, 0), (2, 0.1), dx)[:, 0])


def test_box_walls_open_tank_corners_and_no_overlap():
    lo, hi, dx, nl = np.array([0.0, 0.0]), np.array([3.0, 2.0]), 0.1, 4
    w = g.box_walls(lo, hi, dx, nl, sides=("-x", "+x", "-y"))
    inner = g.lattice_box(lo, hi, dx)
    assert w.shape[0] == (30 + 2 * nl) * (20 + nl) - 30 * 20
    # no wall particle inside the inner box, and none closer than dx to a liquid particle
    inside = np.all((w >= lo) & (w < hi), axis=1)
    assert not inside.any()
    assert cKDTree(inner).query(w)[0].min() == pytest.approx(dx)
    # walls + inner box = one lattice: the extended box
    full = g.lattice_box(lo - np.array([nl * dx, nl * dx]), hi + np.array([nl * dx, 0.0]), dx)
    assert _same_set(np.vstack([w, inner]), full)
    # layer positions of each side
    xs = np.unique(np.round(w[:, 0], 9))
    np.testing.assert_allclose(xs[:nl], lo[0] - (np.arange(nl)[::-1] + 0.5) * dx)
    np.testing.assert_allclose(xs[-nl:], hi[0] + (np.arange(nl) + 0.5) * dx)
    # a liquid particle in the bottom corner sees as many neighbours as one in the bulk
    allp = cKDTree(np.vstack([w, inner]))
    corner, bulk = np.array([0.05, 0.05]), np.array([1.55, 1.05])
    assert len(allp.query_ball_point(corner, 3.5 * dx)) == len(allp.query_ball_point(bulk, 3.5 * dx))


def test_box_walls_3d_all_sides():
    lo, hi = np.zeros(3), np.array([1.0, 1.0, 1.0])
    w = g.box_walls(lo, hi, 0.25, 2, sides=("-x", "+x", "-y", "+y", "-z", "+z"))
    assert w.shape[0] == 8**3 - 4**3
    assert not np.any(np.all((w >= lo) & (w < hi), axis=1))


def test_remove_overlap():
    pts = g.lattice_box((0, 0), (1, 1), 0.1)
    disc = g.ball((0.5, 0.5), 0.2, 0.1)
    kept = g.remove_overlap(pts, disc, 0.15)
    d = cKDTree(disc).query(kept)[0]
    assert d.min() >= 0.15
    dropped = pts.shape[0] - kept.shape[0]
    assert dropped == np.sum(cKDTree(disc).query(pts)[0] < 0.15) and dropped > 0
    assert g.remove_overlap(pts, np.empty((0, 2)), 0.15).shape == pts.shape


def test_lens_on_sphere_volume_and_contact_angle():
    R, V = 25e-6, 1072e-18
    for theta in (30.0, 60.0, 90.0, 120.0):
        x, info = g.lens_on_sphere((0, 0, 0), R, (-1, 0, 0), V, theta, 0.5e-6)
        assert abs(g.lens_volume(R, info["Rd"], theta) - V) <= 1e-9 * V
        assert abs(len(x) * 0.5e-6**3 / V - 1.0) < 0.03  # lattice filling of the analytic lens
        assert np.all(np.linalg.norm(x, axis=1) >= R) and np.all(x[:, 0] < 0)
        # at the contact circle the outward normals of grain and drop meet at θ (physics.md §8)
        d, Rd = info["d"], info["Rd"]
        a = info["base_half_angle"]
        p = R * np.array([-math.cos(a), math.sin(a), 0.0])
        n_g, n_d = p / R, (p - np.array([-d, 0.0, 0.0])) / Rd
        assert abs(math.degrees(math.acos(n_g @ n_d)) - theta) < 1e-6
    # a drop on a huge grain is a flat spherical cap
    Rd = 5e-6
    big = 1.0
    assert abs(g.lens_volume(big, Rd, 90.0) / (2.0 / 3.0 * math.pi * Rd**3) - 1.0) < 1e-4
