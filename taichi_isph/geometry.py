"""NumPy particle generators: lattice boxes, discs/spheres, ellipses, sessile caps, wall layers.

Every generator returns a float64 array of shape ``(n, dim)`` of particle centres on a square (2D)
or cubic (3D) lattice of spacing ``dx``; each particle stands for a cell of volume ``dx**dim``.
Two lattice placements are used:

* box-aligned (``lattice_box``, ``wall_slab``, ``box_walls``): points ``lo + (i + 1/2) dx``, so a box
  ``[lo, hi)`` whose edges are multiples of ``dx`` is tiled by whole cells and wall layers continue
  the same lattice;
* centre-aligned (``ball``, ``ellipsoid``, ``spherical_shell``, ``cap`` horizontally): points
  ``center + (i + 1/2) dx``, so the centre sits at a cell corner between 4 (2D) / 8 (3D) particles and
  the set is exactly mirror-symmetric about every axis plane through the centre.

The sessile-drop geometry (circular segment / spherical cap) follows physics.md §8.
Pure NumPy/SciPy; nothing here imports Taichi.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.spatial import cKDTree

ArrayLike = Sequence[float] | np.ndarray

_AXIS_NAMES = "xyz"
# Relative tolerance for "is this box length a whole number of spacings": keeps [0, 1) with
# dx = 0.1 at 10 cells although 1/0.1 is not exactly 10 in binary floating point.
_EPS = 1.0e-9


# --------------------------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------------------------
def _check_dx(dx: float) -> float:
    if not (np.isfinite(dx) and dx > 0):
        raise ValueError(f"parameter dx={dx!r} not allowed; allowed: finite dx > 0")
    return float(dx)


def _as_point(name: str, value: ArrayLike, dim: int | None = None) -> np.ndarray:
    p = np.asarray(value, dtype=np.float64).reshape(-1)
    if p.size not in (2, 3) or not np.all(np.isfinite(p)):
        raise ValueError(f"parameter {name}={value!r} not allowed; allowed: 2 or 3 finite coordinates")
    if dim is not None and p.size != dim:
        raise ValueError(f"parameter {name}={value!r} not allowed; allowed: {dim} coordinates (dim={dim})")
    return p


def _check_positive(name: str, value: float) -> float:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"parameter {name}={value!r} not allowed; allowed: finite {name} > 0")
    return float(value)


def _check_theta(theta_deg: float) -> float:
    if not (np.isfinite(theta_deg) and 0.0 < theta_deg < 180.0):
        raise ValueError(f"parameter theta_deg={theta_deg!r} not allowed; allowed: 0 < theta_deg < 180")
    return float(theta_deg)


def _check_dim(dim: int) -> int:
    if dim not in (2, 3):
        raise ValueError(f"parameter dim={dim!r} not allowed; allowed: 2 or 3")
    return int(dim)


def _check_up_axis(up_axis: int, dim: int) -> int:
    if up_axis not in range(dim):
        raise ValueError(f"parameter up_axis={up_axis!r} not allowed; allowed: 0 <= up_axis < {dim}")
    return int(up_axis)


# --------------------------------------------------------------------------------------------
# lattice helpers
# --------------------------------------------------------------------------------------------
def _n_cells(length: float, dx: float) -> int:
    """Number of points ``lo + (i + 1/2) dx`` with ``i >= 0`` that lie below ``lo + length``."""
    return max(0, math.ceil(length / dx - 0.5 - _EPS))


def _grid(axes: Sequence[np.ndarray]) -> np.ndarray:
    """Tensor-product grid of 1-D coordinate arrays, shape (prod(len), len(axes)), C order."""
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.reshape(-1) for m in mesh], axis=1).astype(np.float64)


def _centred_offsets(half_extent: float, dx: float) -> np.ndarray:
    """Offsets ``(k + 1/2) dx``, k = -m..m-1, covering [-half_extent, half_extent]; exactly ± symmetric."""
    m = math.ceil(half_extent / dx) + 1
    k = np.arange(-m, m, dtype=np.float64)
    return (k + 0.5) * dx


def _centred_lattice(
    center: np.ndarray, half_extents: np.ndarray, dx: float
) -> tuple[np.ndarray, np.ndarray]:
    """Centre-aligned lattice offsets (relative to ``center``) covering the given half-extents.

    Returns (offsets, points) with points = center + offsets; the offsets are kept separately so
    that shape tests are done on exactly symmetric numbers.
    """
    offsets = _grid([_centred_offsets(float(e), dx) for e in half_extents])
    return offsets, center + offsets


# --------------------------------------------------------------------------------------------
# boxes and walls
# --------------------------------------------------------------------------------------------
def lattice_box(lo: ArrayLike, hi: ArrayLike, dx: float) -> np.ndarray:
    """Box-aligned lattice points ``lo + (i + 1/2) dx`` inside ``[lo, hi)`` on every axis.

    A box whose side lengths are whole multiples of ``dx`` is tiled exactly by
    ``prod((hi - lo)/dx)`` cells of volume ``dx**dim``.
    """
    dx = _check_dx(dx)
    lo_ = _as_point("lo", lo)
    hi_ = _as_point("hi", hi, dim=lo_.size)
    if np.any(hi_ < lo_):
        raise ValueError(f"parameter hi={hi!r} not allowed; allowed: hi >= lo={lo!r} on every axis")
    axes = [lo_[a] + (np.arange(_n_cells(hi_[a] - lo_[a], dx)) + 0.5) * dx for a in range(lo_.size)]
    return _grid(axes)


def wall_slab(lo: ArrayLike, hi: ArrayLike, dx: float) -> np.ndarray:
    """A block of wall particles filling ``[lo, hi)``; same lattice rule as :func:`lattice_box`."""
    return lattice_box(lo, hi, dx)


def _parse_sides(sides: Sequence[str], dim: int) -> tuple[set[int], set[int]]:
    if isinstance(sides, str):
        sides = (sides,)
    allowed = [f"{s}{_AXIS_NAMES[a]}" for a in range(dim) for s in "-+"]
    minus, plus = set(), set()
    for side in sides:
        if side not in allowed:
            raise ValueError(f"parameter sides={tuple(sides)!r} not allowed; allowed: a subset of {allowed}")
        (minus if side[0] == "-" else plus).add(_AXIS_NAMES.index(side[1]))
    return minus, plus


def box_walls(
    inner_lo: ArrayLike,
    inner_hi: ArrayLike,
    dx: float,
    n_layers: int,
    sides: Sequence[str] = ("-x", "+x", "-y", "+y"),
) -> np.ndarray:
    """Wall particles in ``n_layers`` layers outside the inner box ``[inner_lo, inner_hi)``.

    On the side ``"-a"`` the layers lie at ``inner_lo[a] - (k + 1/2) dx`` and on ``"+a"`` at
    ``inner_hi[a] + (k + 1/2) dx``, k = 0..n_layers-1; along the other axes they continue the inner
    lattice ``inner_lo + (i + 1/2) dx`` (the same lattice as :func:`lattice_box` when the inner box
    is a whole number of spacings long). The walls are the tensor-product lattice of the box
    extended by ``n_layers dx`` on every named side, minus the inner box: the corners between two
    named sides are filled, so a liquid particle in a corner of an open tank ``("-x", "+x", "-y")``
    sees full kernel support as long as ``n_layers dx`` covers the support radius. Along an axis with
    no named side the walls span only the inner range (the right choice for a periodic axis).
    No wall particle lies inside the inner box.
    """
    dx = _check_dx(dx)
    lo = _as_point("inner_lo", inner_lo)
    hi = _as_point("inner_hi", inner_hi, dim=lo.size)
    if np.any(hi < lo):
        raise ValueError(f"parameter inner_hi={inner_hi!r} not allowed; allowed: inner_hi >= inner_lo")
    if int(n_layers) != n_layers or n_layers < 1:
        raise ValueError(f"parameter n_layers={n_layers!r} not allowed; allowed: integer >= 1")
    n_layers = int(n_layers)
    minus, plus = _parse_sides(sides, lo.size)
    k = np.arange(n_layers, dtype=np.float64)
    coords, interior = [], []
    for a in range(lo.size):
        parts, flags = [], []
        if a in minus:
            parts.append(lo[a] - (k[::-1] + 0.5) * dx)
            flags.append(np.zeros(n_layers, bool))
        inner = lo[a] + (np.arange(_n_cells(hi[a] - lo[a], dx)) + 0.5) * dx
        parts.append(inner)
        flags.append(np.ones(inner.size, bool))
        if a in plus:
            parts.append(hi[a] + (k + 0.5) * dx)
            flags.append(np.zeros(n_layers, bool))
        coords.append(np.concatenate(parts))
        interior.append(np.concatenate(flags))
    points = _grid(coords)
    inside = np.all(_grid(interior).astype(bool), axis=1)
    return points[~inside]


# --------------------------------------------------------------------------------------------
# discs, spheres, ellipses, shells
# --------------------------------------------------------------------------------------------
def ball(center: ArrayLike, radius: float, dx: float) -> np.ndarray:
    """Disc (2D) / sphere (3D): centre-aligned lattice points with ``|x - center| < radius``.

    The dimension is ``len(center)``. The set is mirror-symmetric about every axis plane through
    ``center`` (the centre sits between 4 / 8 particles); its count approximates
    ``pi r^2 / dx^2`` (2D) or ``4/3 pi r^3 / dx^3`` (3D).
    """
    dx = _check_dx(dx)
    c = _as_point("center", center)
    radius = _check_positive("radius", radius)
    off, pts = _centred_lattice(c, np.full(c.size, radius), dx)
    return pts[np.einsum("ij,ij->i", off, off) < radius * radius]


def ellipsoid(center: ArrayLike, semi_axes: ArrayLike, dx: float) -> np.ndarray:
    """Ellipse (2D) / ellipsoid (3D): centre-aligned lattice points with ``sum((x_a/s_a)^2) < 1``."""
    dx = _check_dx(dx)
    c = _as_point("center", center)
    s = np.asarray(semi_axes, dtype=np.float64).reshape(-1)
    if s.size != c.size or not np.all(np.isfinite(s) & (s > 0)):
        raise ValueError(
            f"parameter semi_axes={semi_axes!r} not allowed; allowed: {c.size} finite values > 0"
        )
    off, pts = _centred_lattice(c, s, dx)
    return pts[np.sum((off / s) ** 2, axis=1) < 1.0]


def spherical_shell(
    center: ArrayLike,
    r_outer: float,
    thickness: float,
    dx: float,
    region: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """Shell of a disc/sphere: centre-aligned points with ``r_outer - thickness <= |x - c| < r_outer``.

    ``region``, if given, is a mask function ``region(points) -> bool array`` applied to the
    shell points (absolute coordinates), e.g. ``lambda p: p[:, 1] > c[1]`` for the upper half, to
    build only the part of a grain that faces the liquid.
    """
    dx = _check_dx(dx)
    c = _as_point("center", center)
    r_outer = _check_positive("r_outer", r_outer)
    if not (np.isfinite(thickness) and 0 < thickness <= r_outer):
        raise ValueError(
            f"parameter thickness={thickness!r} not allowed; allowed: 0 < thickness <= r_outer={r_outer}"
        )
    off, pts = _centred_lattice(c, np.full(c.size, r_outer), dx)
    r2 = np.einsum("ij,ij->i", off, off)
    r_inner = r_outer - thickness
    pts = pts[(r2 < r_outer * r_outer) & (r2 >= r_inner * r_inner)]
    if region is not None:
        keep = np.asarray(region(pts), dtype=bool).reshape(-1)
        if keep.shape != (pts.shape[0],):
            raise ValueError("parameter region must return one bool per point; allowed: mask of shape (n,)")
        pts = pts[keep]
    return pts


# --------------------------------------------------------------------------------------------
# sessile drop: circular segment (2D) / spherical cap (3D), physics.md §8
# --------------------------------------------------------------------------------------------
def cap_area(R: float, theta_deg: float, dim: int) -> float:
    """Area A = R^2 (θ − sinθ cosθ) of a circular segment (2D) or volume
    V = (π R^3 / 3)(1 − cosθ)^2 (2 + cosθ) of a spherical cap (3D) of contact angle θ (physics.md §8).
    """
    R = _check_positive("R", R)
    t = math.radians(_check_theta(theta_deg))
    if _check_dim(dim) == 2:
        return R * R * (t - math.sin(t) * math.cos(t))
    c = math.cos(t)
    return math.pi * R**3 / 3.0 * (1.0 - c) ** 2 * (2.0 + c)


def cap_radius_for_area(area_or_volume: float, theta_deg: float, dim: int) -> float:
    """Sphere radius R of the segment (2D, area) or cap (3D, volume) of contact angle θ: inverse of
    :func:`cap_area` (physics.md §8)."""
    v = _check_positive("area_or_volume", area_or_volume)
    unit = cap_area(1.0, theta_deg, dim)
    return (v / unit) ** (1.0 / dim)


def cap_base_half_width(R: float, theta_deg: float) -> float:
    """Base half-width (2D) / base radius (3D) of the cap: a = R sinθ (physics.md §8)."""
    return _check_positive("R", R) * math.sin(math.radians(_check_theta(theta_deg)))


def cap_height(R: float, theta_deg: float) -> float:
    """Apex height of the cap above its base plane: H = R (1 − cosθ) (physics.md §8)."""
    return _check_positive("R", R) * (1.0 - math.cos(math.radians(_check_theta(theta_deg))))


def cap(
    base_center: ArrayLike,
    radius: float,
    theta_deg: float,
    dx: float,
    up_axis: int = 1,
) -> np.ndarray:
    """Sessile drop: circular segment (2D) / spherical cap (3D) of sphere radius ``radius`` and
    contact angle θ, resting on the plane through ``base_center`` perpendicular to ``up_axis``.

    The sphere centre is ``base_center − radius cosθ e_up`` (physics.md §8), the liquid on the
    ``+e_up`` side. Lattice rows lie at ``plane + (k + 1/2) dx`` (k >= 0) so the first layer sits
    half a spacing above the plane (a wall lattice below, e.g. from :func:`box_walls`, continues it);
    horizontally the lattice is centre-aligned on ``base_center`` (mirror-symmetric). Kept: points
    inside the sphere (``|x − c| < radius``) and above the plane. Works for θ > 90° too (the
    overhanging part is included).
    """
    dx = _check_dx(dx)
    b = _as_point("base_center", base_center)
    radius = _check_positive("radius", radius)
    theta = math.radians(_check_theta(theta_deg))
    up = _check_up_axis(up_axis, b.size)
    h_max = radius * (1.0 - math.cos(theta))
    axes = []
    for a in range(b.size):
        if a == up:
            axes.append((np.arange(_n_cells(h_max, dx)) + 0.5) * dx)
        else:
            axes.append(_centred_offsets(radius, dx))
    off = _grid(axes)  # offsets relative to base_center
    off_c = off.copy()
    off_c[:, up] += radius * math.cos(theta)  # relative to the sphere centre
    inside = np.einsum("ij,ij->i", off_c, off_c) < radius * radius
    return b + off[inside]


# --------------------------------------------------------------------------------------------
# a drop on a sphere (pendular liquid on a grain)
# --------------------------------------------------------------------------------------------
def lens_distance(R: float, Rd: float, theta_deg: float) -> float:
    """Centre distance d of a drop sphere (radius Rd) meeting a grain sphere (radius R) at contact angle θ:
    at the contact circle the outward normals satisfy n_grain·n_drop = cosθ, so d² = R² + Rd² − 2 R Rd cosθ."""
    t = math.radians(_check_theta(theta_deg))
    return math.sqrt(R * R + Rd * Rd - 2.0 * R * Rd * math.cos(t))


def lens_volume(R: float, Rd: float, theta_deg: float) -> float:
    """Liquid volume of a drop of sphere radius Rd on a grain of radius R at contact angle θ (3D): the drop
    sphere minus its intersection with the grain,
    V_int = π (R + Rd − d)² (d² + 2dRd − 3Rd² + 2dR + 6RRd − 3R²) / (12 d)."""
    R, Rd = _check_positive("R", R), _check_positive("Rd", Rd)
    d = lens_distance(R, Rd, theta_deg)
    poly = d * d + 2 * d * Rd - 3 * Rd * Rd + 2 * d * R + 6 * R * Rd - 3 * R * R
    v_int = math.pi * (R + Rd - d) ** 2 * poly / (12 * d)
    return 4.0 / 3.0 * math.pi * Rd**3 - v_int


def lens_on_sphere(
    grain_centre: ArrayLike, R: float, direction: ArrayLike, volume: float, theta_deg: float, dx: float
) -> tuple[np.ndarray, dict]:
    """A sessile drop of ``volume`` [m³] and contact angle θ on a sphere of radius R (3D): the part of the
    drop sphere outside the grain, on the lattice centre-aligned on ``grain_centre`` (the one of
    :func:`spherical_shell`, so liquid and shell continue each other), placed on the side ``direction``.

    Returns (points, info) with info = {Rd, d, apex (height of the drop's top above the grain surface),
    base_half_angle (of the wetted cap seen from the grain centre) [rad]}.
    """
    from scipy.optimize import brentq

    dx = _check_dx(dx)
    c = _as_point("grain_centre", grain_centre, dim=3)
    R = _check_positive("R", R)
    volume = _check_positive("volume", volume)
    e = np.asarray(direction, float).reshape(-1)
    if e.size != 3 or not np.linalg.norm(e) > 0:
        raise ValueError(f"parameter direction={direction!r} not allowed; allowed: a non-zero 3-vector")
    e = e / np.linalg.norm(e)
    f = lambda rd: lens_volume(R, rd, theta_deg) - volume
    hi = R
    while f(hi) < 0:
        hi *= 2.0
    Rd = brentq(f, 1e-6 * R, hi, xtol=1e-12 * R)
    d = lens_distance(R, Rd, theta_deg)
    cd = c + d * e
    reach = d + Rd
    off, pts = _centred_lattice(c, np.full(3, reach), dx)
    r_g = np.einsum("ij,ij->i", off, off)
    rel = pts - cd
    inside = (np.einsum("ij,ij->i", rel, rel) < Rd * Rd) & (r_g >= R * R)
    cos_base = (R * R + d * d - Rd * Rd) / (2.0 * R * d)
    info = {"Rd": Rd, "d": d, "apex": d + Rd - R, "base_half_angle": math.acos(max(-1.0, min(1.0, cos_base)))}
    return pts[inside], info


# --------------------------------------------------------------------------------------------
# combining sets
# --------------------------------------------------------------------------------------------
def remove_overlap(points: np.ndarray, others: np.ndarray, min_dist: float) -> np.ndarray:
    """Drop the points that lie closer than ``min_dist`` to any point of ``others`` (cKDTree)."""
    pts = np.asarray(points, dtype=np.float64)
    oth = np.asarray(others, dtype=np.float64)
    if not (np.isfinite(min_dist) and min_dist >= 0):
        raise ValueError(f"parameter min_dist={min_dist!r} not allowed; allowed: finite min_dist >= 0")
    if pts.ndim != 2:
        raise ValueError(f"parameter points of shape {pts.shape} not allowed; allowed: (n, dim)")
    if pts.shape[0] == 0 or oth.size == 0 or min_dist == 0:
        return pts.copy()
    if oth.ndim != 2 or oth.shape[1] != pts.shape[1]:
        raise ValueError(f"parameter others of shape {oth.shape} not allowed; allowed: (m, {pts.shape[1]})")
    d, _ = cKDTree(oth).query(pts, k=1, distance_upper_bound=min_dist)
    return pts[~(d < min_dist)]
