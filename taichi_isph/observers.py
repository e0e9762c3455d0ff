"""Read-only measurements on particle positions (NumPy arrays of shape (n, dim)).

Everything is vectorised over particles (cKDTree pair queries, ``np.bincount``, sparse graphs);
nothing here imports Taichi or changes its inputs. Conventions: ``dx`` is the initial particle
spacing, each particle stands for a cell of volume ``dx**dim`` centred on it, ``up_axis`` is the
substrate normal (liquid on the + side) and ``substrate_level`` the coordinate of the substrate
*plane* (the wall surface, half a spacing below the first liquid layer, as built by
``geometry.cap``/``geometry.box_walls``).

Half-spacing corrections: particle centres lie on average half a spacing inside the surface of
the region they fill, so lengths measured on centres get ``+ dx/2`` per free end (heights, base
half-widths, fitted radii); each is stated where it is applied.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

# Free-surface threshold on the position divergence ∇·r (physics.md §5), per dimension.
DIV_R_THRESHOLD = {2: 1.5, 3: 2.4}
DEFAULT_H_OVER_DX = 1.5


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _points(name: str, x: np.ndarray, min_rows: int = 1) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] not in (2, 3) or a.shape[0] < min_rows:
        raise ValueError(
            f"parameter {name} of shape {a.shape} not allowed; allowed: (n, 2) or (n, 3) with n >= {min_rows}"
        )
    return a


def _positive(name: str, value: float) -> float:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"parameter {name}={value!r} not allowed; allowed: finite {name} > 0")
    return float(value)


def _axis(name: str, value: int, dim: int) -> int:
    if value not in range(dim):
        raise ValueError(f"parameter {name}={value!r} not allowed; allowed: 0 <= {name} < {dim}")
    return int(value)


def _horizontal_axis(up_axis: int, dim: int, horizontal_axis: int | None) -> int:
    if horizontal_axis is None:
        return min(a for a in range(dim) if a != up_axis)
    h = _axis("horizontal_axis", horizontal_axis, dim)
    if h == up_axis:
        raise ValueError(f"parameter horizontal_axis={h} not allowed; allowed: an axis other than up_axis")
    return h


def _wendland_r_dwdr(r: np.ndarray, h: float, dim: int) -> np.ndarray:
    """r dW/dr of the Wendland C2 kernel, support 2h (physics.md §2): dW/dq = −5 α_d q (1 − q/2)^3."""
    alpha = 7.0 / (4.0 * math.pi * h * h) if dim == 2 else 21.0 / (16.0 * math.pi * h**3)
    q = r / h
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    return -5.0 * alpha * q * q * t**3


def _mirror(x: np.ndarray, level: float, up_axis: int) -> np.ndarray:
    """Mirror images of ``x`` in the plane ``x[up_axis] = level``."""
    m = x.copy()
    m[:, up_axis] = 2.0 * level - m[:, up_axis]
    return m


# --------------------------------------------------------------------------------------------
# free surface
# --------------------------------------------------------------------------------------------
def position_divergence(
    x: np.ndarray, dx: float, h: float | None = None, support: np.ndarray | None = None
) -> np.ndarray:
    """∇·r_i = −Σ_j V_j r_ij·∇W_ij = −Σ_j V_j r dW/dr (physics.md §5), V_j = dx^dim.

    Sums over the particles of ``x`` and, if given, the extra ``support`` particles (walls, mirror
    images) that fill the kernel support. Equals ``dim`` for full support (to the lattice-sum error:
    1.995 in 2D, 3.002 in 3D on a square/cubic lattice at h = 1.5 dx) and drops at a surface.
    """
    x = _points("x", x)
    dx = _positive("dx", dx)
    dim = x.shape[1]
    h = DEFAULT_H_OVER_DX * dx if h is None else _positive("h", h)
    n = x.shape[0]
    tree = cKDTree(x)
    pairs = tree.query_pairs(2.0 * h, output_type="ndarray")
    r = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    c = -(dx**dim) * _wendland_r_dwdr(r, h, dim)
    div = np.bincount(pairs[:, 0], c, n) + np.bincount(pairs[:, 1], c, n)
    if support is not None and np.size(support) > 0:
        s = _points("support", support)
        if s.shape[1] != dim:
            raise ValueError(f"parameter support of shape {s.shape} not allowed; allowed: (m, {dim})")
        sdm = tree.sparse_distance_matrix(cKDTree(s), 2.0 * h, output_type="ndarray")
        div += np.bincount(sdm["i"], -(dx**dim) * _wendland_r_dwdr(sdm["v"], h, dim), n)
    return div


def free_surface(
    x: np.ndarray,
    dx: float,
    h: float | None = None,
    support: np.ndarray | None = None,
    threshold: float | None = None,
) -> np.ndarray:
    """Boolean mask of the free-surface particles of ``x``: ∇·r_i < threshold (physics.md §5).

    Criterion: the position divergence of :func:`position_divergence` with a Wendland C2 kernel,
    h = 1.5 dx by default, below 1.5 (2D) / 2.4 (3D), i.e. about 3/4 of its full-support value
    ``dim``. Particles in ``support`` (walls, mirror images) count as neighbours but are not
    classified, so a liquid layer touching a wall is not flagged.

    Measured on lattice discs/spheres (radii 4–40 dx in 2D, 4–14 dx in 3D), it flags every particle
    that lacks one of its 2·dim axis neighbours (largest such ∇·r: 1.450 in 2D, 2.340 in 3D) and
    no particle that has all its nearest (axis) and diagonal (2D) / edge (3D) neighbours (smallest
    such ∇·r: 1.740 in 2D, 2.588 in 3D); some step-corner particles that miss only a diagonal
    neighbour lie in between (2D: ∇·r ≥ 1.485; none flagged at R = 20 dx). The same holds for
    positions jittered by ±0.1 dx. A drop, not a single row: needs a few layers to be meaningful.
    """
    x = _points("x", x)
    thr = DIV_R_THRESHOLD[x.shape[1]] if threshold is None else float(threshold)
    return position_divergence(x, dx, h, support) < thr


def _surface_on_substrate(x: np.ndarray, level: float, dx: float, up_axis: int) -> np.ndarray:
    """Free surface of a liquid resting on the plane ``x[up_axis] = level``.

    The liquid's mirror image below the plane stands in for the wall, so the layer touching the
    substrate is not a free surface but the liquid–gas interface down to the contact line is.
    """
    return free_surface(x, dx, support=_mirror(x, level, up_axis))


# --------------------------------------------------------------------------------------------
# circle / sphere fit
# --------------------------------------------------------------------------------------------
def circle_fit(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Algebraic circle (2D) / sphere (3D) fit by Taubin's method (Taubin 1991, IEEE PAMI 13, 1115).

    Fits A|x|² + B·x + C = 0 minimising Σ P(x_i)² subject to the mean squared gradient
    (1/N) Σ |∇P(x_i)|² = 1. With centred, scaled data (mean x = 0) C = −A⟨|x|²⟩ eliminates C and
    the constraint becomes 4A²⟨|x|²⟩ + |B|² = 1, so the solution is the smallest right singular
    vector of [|x|² − ⟨|x|²⟩, x] D^{-1/2}, D = diag(4⟨|x|²⟩, 1, …, 1). Unlike the Kåsa fit it is not
    biased towards small radii on short arcs. Returns (center, radius).
    """
    p = _points("points", points, min_rows=0)
    dim = p.shape[1]
    if p.shape[0] < dim + 1:
        raise ValueError(f"parameter points has {p.shape[0]} rows; allowed: at least dim + 1 = {dim + 1}")
    mean = p.mean(axis=0)
    xc = p - mean
    scale = math.sqrt(np.mean(np.einsum("ij,ij->i", xc, xc)))
    if scale == 0:
        raise ValueError("parameter points are all equal; allowed: points spanning a circle/sphere")
    xc /= scale
    z = np.einsum("ij,ij->i", xc, xc)
    zbar = z.mean()
    d_inv_sqrt = np.concatenate(([1.0 / math.sqrt(4.0 * zbar)], np.ones(dim)))
    w = np.column_stack([z - zbar, xc]) * d_inv_sqrt
    _, _, vt = np.linalg.svd(w, full_matrices=False)
    a = vt[-1] * d_inv_sqrt
    big_a, big_b = a[0], a[1:]
    if abs(big_a) < 1e-12 * np.linalg.norm(big_b):
        raise ValueError("parameter points lie on a line/plane; allowed: points on a circle/sphere")
    center = -big_b / (2.0 * big_a)
    radius = math.sqrt(float(big_b @ big_b) / (4.0 * big_a * big_a) + zbar)
    return mean + scale * center, scale * radius


# --------------------------------------------------------------------------------------------
# contact angles (physics.md §8–§10)
# --------------------------------------------------------------------------------------------
def _plane_slice(x: np.ndarray, up_axis: int, horizontal_axis: int, dx: float) -> np.ndarray:
    """Mask of the particles used by 2D profile measurements: all in 2D; in 3D the slab
    −dx/2 <= x_k − x̄_k < dx/2 about the horizontal–up plane through the centroid (half-open, with
    a 1e-9 relative tolerance, so that it holds exactly one layer of a lattice whether the centroid
    lies on a lattice plane or between two)."""
    if x.shape[1] == 2:
        return np.ones(x.shape[0], bool)
    k = ({0, 1, 2} - {up_axis, horizontal_axis}).pop()
    d = x[:, k] - x[:, k].mean()
    half = 0.5 * dx
    return (d >= -half * (1.0 + 1e-9)) & (d < half * (1.0 - 1e-9))


def contact_angle_regression(
    x_liquid: np.ndarray,
    substrate_level: float,
    dx: float,
    up_axis: int = 1,
    n: int = 6,
    horizontal_axis: int | None = None,
) -> tuple[float, float]:
    """The paper's contact angle (Nair & Pöschel 2017, Fig. 1; physics.md §9): on each side of the
    drop, the ``n`` free-surface particles nearest the substrate, regressed linearly as horizontal
    position against height; the tangent's angle with the substrate is measured inside the liquid
    (θ < 90° for a spreading drop). Returns (theta_left_deg, theta_right_deg).

    Free surface: :func:`free_surface` with the liquid's mirror image below the substrate as
    support (so the layer on the wall is not a surface). Sides: horizontal position below/above the
    drop's centroid; ties in height are broken in favour of the particles farther out. In 3D the
    profile is the horizontal–up plane through the centroid (one layer: particles within dx/2 of it).
    With slope b = d(horizontal)/d(height): θ_right = atan2(1, −b), θ_left = atan2(1, b).
    Biased at modest resolution on ideal shapes (physics.md §10; see tests/test_observers.py).
    """
    x = _points("x_liquid", x_liquid, min_rows=4)
    dx = _positive("dx", dx)
    dim = x.shape[1]
    up = _axis("up_axis", up_axis, dim)
    hor = _horizontal_axis(up, dim, horizontal_axis)
    if int(n) != n or n < 2:
        raise ValueError(f"parameter n={n!r} not allowed; allowed: integer n >= 2")
    surf = _surface_on_substrate(x, substrate_level, dx, up) & _plane_slice(x, up, hor, dx)
    centre = x[:, hor].mean()
    angles = []
    for sign in (-1.0, 1.0):  # left, right
        sel = surf & (sign * (x[:, hor] - centre) > 0)
        hz, out = x[sel, up], sign * (x[sel, hor] - centre)
        order = np.lexsort((-out, hz))[: int(n)]
        hz, xs = hz[order], x[sel, hor][order]
        if hz.size < 2 or np.ptp(hz) == 0:
            angles.append(float("nan"))
            continue
        b = np.polyfit(hz, xs, 1)[0]  # d(horizontal)/d(height)
        angles.append(math.degrees(math.atan2(1.0, -sign * b)))
    return angles[0], angles[1]


def contact_angle_circle(x_liquid: np.ndarray, substrate_level: float, dx: float, up_axis: int = 1) -> float:
    """Contact angle from a circle (2D) / sphere (3D) fitted to the free surface (physics.md §10).

    Fits :func:`circle_fit` to the free-surface particles higher than ``substrate_level + 2 dx``
    (the contact region excluded), then cosθ = (substrate_level − c_up)/R with R = R_fit + dx/2:
    the surface particles' centres lie about half a spacing inside the liquid surface (on ideal
    lattice segments this correction moves θ by up to ~2°, towards the true value).
    """
    x = _points("x_liquid", x_liquid, min_rows=4)
    dx = _positive("dx", dx)
    up = _axis("up_axis", up_axis, x.shape[1])
    surf = _surface_on_substrate(x, substrate_level, dx, up) & (x[:, up] > substrate_level + 2.0 * dx)
    if surf.sum() < x.shape[1] + 1:
        raise ValueError("too few free-surface particles above substrate_level + 2 dx to fit a circle")
    c, r_fit = circle_fit(x[surf])
    cos_t = (substrate_level - c[up]) / (r_fit + 0.5 * dx)
    return math.degrees(math.acos(float(np.clip(cos_t, -1.0, 1.0))))


def contact_angle_bridge(x_liquid: np.ndarray, plates: tuple[float, float], dx: float, axis: int = 0,
                         up_axis: int = 1) -> tuple[float, float]:
    """Contact angles of the two menisci of a liquid bridge between plates at ``plates`` = (lo, hi)
    along ``up_axis`` (:func:`taichi_isph.scenarios.plate_bridge`), (left, right) along ``axis``.

    With no gravity each meniscus is a circular arc symmetric about mid-gap that meets both plates at θ:
    with u = distance from mid-gap and k the signed curvature (k > 0 concave, i.e. θ < 90°) its outer
    edge is x(u) = x₀ ± k u²/(1 + √(1 − k²u²)), and cos θ = k·gap/2. The edge of each row of particles
    one spacing tall (its outermost centre + dx/2), for rows more than 2 dx from either plate, is
    fitted for (x₀, k) by least squares (lengths in dx); a flat meniscus (k = 0) is no special case."""
    from scipy.optimize import least_squares

    x = _points("x_liquid", x_liquid, min_rows=4)
    dx = _positive("dx", dx)
    lo, hi = float(plates[0]), float(plates[1])
    mid_gap, half_gap = 0.5 * (lo + hi), 0.5 * (hi - lo)
    row = np.floor((x[:, up_axis] - lo) / dx).astype(int)
    n_rows = int(round((hi - lo) / dx))
    inner = (row >= 2) & (row < n_rows - 2)
    centre = x[:, axis].mean()
    kmax = (1.0 - 1e-9) * dx / half_gap  # |cos θ| ≤ 1, k in 1/dx
    out = []
    for side in (-1.0, 1.0):
        sel = inner & ((x[:, axis] - centre) * side > 0)
        rows = np.unique(row[sel])
        if len(rows) < 3:
            raise ValueError(f"too few particle rows on the {'left' if side < 0 else 'right'} meniscus")
        # outermost centre of each row + dx/2, mirrored so that the liquid lies at smaller values; in dx
        edge = (np.array([(side * x[sel & (row == r), axis]).max() for r in rows]) + 0.5 * dx) / dx
        u = (lo + (rows + 0.5) * dx - mid_gap) / dx

        def resid(q, u=u, edge=edge):
            x0, k = q
            return x0 + k * u**2 / (1.0 + np.sqrt(np.maximum(1.0 - (k * u) ** 2, 0.0))) - edge

        fit = least_squares(resid, x0=[edge.min(), 0.0], bounds=([-np.inf, -kmax], [np.inf, kmax]))
        out.append(math.degrees(math.acos(float(np.clip(fit.x[1] * half_gap / dx, -1.0, 1.0)))))
    return out[0], out[1]


def contact_angle_cap(
    x_liquid: np.ndarray, substrate_level: float, dx: float, up_axis: int = 1
) -> dict[str, float]:
    """Contact angle from the cap geometry tan(θ/2) = H/a (physics.md §8).

    H = (highest particle centre − substrate_level) + dx/2: the top particle's cell reaches half a
    spacing above its centre. a = half the extent of the lowest layer (particles within dx/2 of the
    lowest centre) + dx/2: the end particles' cells reach half a spacing beyond their centres (in
    3D the mean over both horizontal axes). The lowest layer sits dx/2 above the plane, where the
    true half-width differs from a by ≈ (dx/2)·|cot θ| (a ~2° effect at a = 10 dx). Returns
    dict(theta_deg, base_half_width, height).
    """
    x = _points("x_liquid", x_liquid)
    dx = _positive("dx", dx)
    dim = x.shape[1]
    up = _axis("up_axis", up_axis, dim)
    hz = x[:, up]
    height = hz.max() - substrate_level + 0.5 * dx
    low = x[hz < hz.min() + 0.5 * dx]
    halves = [0.5 * np.ptp(low[:, a]) + 0.5 * dx for a in range(dim) if a != up]
    a = float(np.mean(halves))
    theta = 2.0 * math.degrees(math.atan2(height, a))
    return {"theta_deg": theta, "base_half_width": a, "height": float(height)}


# --------------------------------------------------------------------------------------------
# topology, shape and heights
# --------------------------------------------------------------------------------------------
def clusters(x: np.ndarray, link_radius: float) -> np.ndarray:
    """Connected components of the graph linking particles closer than ``link_radius``.

    Returns an int label per particle, 0 for the largest cluster, 1 for the next, … (ties by
    first particle index), e.g. to count satellite droplets after a bridge ruptures.
    """
    x = _points("x", x, min_rows=0)
    link_radius = _positive("link_radius", link_radius)
    n = x.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(x).query_pairs(link_radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    order = np.argsort(-np.bincount(labels), kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return rank[labels].astype(np.int64)


def cluster_contacts(
    x: np.ndarray, link_radius: float, centres: np.ndarray, radius: float, reach: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Liquid clusters (:func:`clusters`) and the spheres (grains) each one touches.

    Returns (labels, size, touches, inside): the cluster label of every particle, the particle count of
    every cluster, a bool array (n_spheres, n_clusters) that is True where a cluster has a particle within
    ``radius + reach`` of the sphere's centre, and the number of particles inside a sphere (|x − c| < radius,
    a leak). E.g. a liquid bridge is a cluster touching two grains, a satellite one touching none.
    """
    x = _points("x", x, min_rows=0)
    c = np.asarray(centres, dtype=float).reshape(-1, x.shape[1])
    lab = clusters(x, link_radius)
    n_lab = int(lab.max()) + 1 if lab.size else 0
    size = np.bincount(lab, minlength=n_lab)
    dist = np.linalg.norm(x[None, :, :] - c[:, None, :], axis=2)  # (n_spheres, n_particles)
    touches = np.array([np.bincount(lab, weights=d < radius + reach, minlength=n_lab) > 0 for d in dist],
                       dtype=bool).reshape(len(c), n_lab)
    return lab, size, touches, int(np.count_nonzero(dist < radius))


def surface_radius_stats(x: np.ndarray, dx: float) -> tuple[float, float]:
    """(mean, std) of the distance of the free-surface particles to the centroid of ``x``;
    std/mean measures roundness (physics.md §10: a square drop relaxed to 0.0036)."""
    x = _points("x", x)
    r = np.linalg.norm(x[free_surface(x, dx)] - x.mean(axis=0), axis=1)
    return float(r.mean()), float(r.std())


def deformation(x: np.ndarray, axis: int = 0) -> float:
    """Signed ellipticity from the second moments about the centroid, I_aa = ⟨(x_a − x̄_a)²⟩:
    (I_aa − I_bb)/(I_aa + I_bb) in 2D (b the other axis); in 3D I_bb is the mean of the other two.

    For a filled ellipse of semi-axes a (along ``axis``) and b it is (a² − b²)/(a² + b²) ≈ 2(a−b)/(a+b).
    Its sign changes tell whether an elliptic drop oscillates through round (physics.md §8, §10).
    """
    x = _points("x", x, min_rows=2)
    axis = _axis("axis", axis, x.shape[1])
    var = x.var(axis=0)
    other = np.delete(var, axis).mean()
    return float((var[axis] - other) / (var[axis] + other))


def zero_crossings(t, d) -> np.ndarray:
    """Times where the sampled signal d(t) changes sign, each interpolated linearly between its two samples.

    A sample exactly at zero counts once, at its own time. With ``oscillation_period`` this reads the mode-2
    period of an oscillating drop from ``deformation`` samples (physics.md §8: Rayleigh's period).
    """
    t = np.asarray(t, dtype=float)
    d = np.asarray(d, dtype=float)
    if t.ndim != 1 or t.shape != d.shape:
        raise ValueError(f"t and d must be 1D arrays of equal length (got shapes {t.shape} and {d.shape})")
    s = np.sign(d)
    i = np.flatnonzero((s[:-1] != s[1:]) & (s[:-1] != 0))
    return t[i] - d[i] * (t[i + 1] - t[i]) / (d[i + 1] - d[i])


def oscillation_period(t, d) -> float:
    """Period of an oscillation from its zero crossings: twice their mean spacing; NaN with fewer than two."""
    c = zero_crossings(t, d)
    return 2.0 * float(np.mean(np.diff(c))) if len(c) >= 2 else float("nan")


def modified_young_fit(base_radius, theta_deg) -> dict:
    """The size dependence of a 3D sessile drop's angle by the modified Young equation (Gibbs line tension τ; e.g.
    Amirfazli & Neumann 2004, Adv. Colloid Interface Sci. 110, 121, eq. 1):

        cos θ(a) = cos θ∞ − τ / (σ a)

    fitted by least squares in cos θ to drops of contact-line radius ``base_radius`` (a, any length unit) and angle
    ``theta_deg``. Returns θ∞ [deg], τ/σ (in a's unit; negative: smaller drops spread more), the fitted angles and
    the rms residual [deg] (0 for two drops: no check of the form). Needs ≥ 2 distinct radii."""
    a = np.asarray(base_radius, dtype=float)
    theta = np.asarray(theta_deg, dtype=float)
    if a.shape != theta.shape or a.ndim != 1 or np.unique(a).size < 2 or np.any(a <= 0):
        raise ValueError(f"base_radius={a.tolist()} not allowed; allowed: >= 2 distinct positive radii, one per angle")
    theta_inf, tau_over_sigma, fit = _cos_line_fit(-1.0 / a, theta)
    return {"theta_inf_deg": theta_inf, "tau_over_sigma": tau_over_sigma, **fit}


def _cos_line_fit(x: np.ndarray, theta: np.ndarray):
    """cos θ = c0 + k x by least squares in cos θ: (θ at x = 0 [deg], k, {fitted_deg, rms_residual_deg})."""
    design = np.c_[np.ones_like(x), x]
    (c0, slope), *_ = np.linalg.lstsq(design, np.cos(np.radians(theta)), rcond=None)
    fitted = np.degrees(np.arccos(np.clip(design @ [c0, slope], -1.0, 1.0)))
    return (float(np.degrees(np.arccos(np.clip(c0, -1.0, 1.0)))), float(slope),
            {"fitted_deg": fitted.tolist(), "rms_residual_deg": float(np.sqrt(np.mean((fitted - theta) ** 2)))})


def cap_laplace_pressure(base_radius, theta_deg, dim: int):
    """Laplace pressure over σ of a sessile cap (2D circular segment, 3D spherical cap) of base half-width a and
    angle θ: (dim − 1)/R with R = a / sin θ, in 1/(a's unit). Positive for every θ in (0°, 180°)."""
    if dim not in (2, 3):
        raise ValueError(f"dim={dim} not allowed; allowed: 2 or 3")
    a = np.asarray(base_radius, dtype=float)
    return (dim - 1) * np.sin(np.radians(np.asarray(theta_deg, dtype=float))) / a


def pressure_angle_fit(pressure, theta_deg) -> dict:
    """The contact angle as a function of the liquid's pressure at the line (linear in cos θ):

        cos θ(p) = cos θ_p0 + k p

    fitted by least squares in cos θ to runs of Laplace pressure over σ ``pressure`` (``cap_laplace_pressure``, any
    inverse length) and angle ``theta_deg``. The alternative reading of :func:`modified_young_fit`'s size
    dependence: the solved wall pressure's tangential push at the contact line (pressure.py) scales with the
    liquid's pressure there, so drops (p > 0) and wetting bridges (p < 0) of one wall would lie on one line (measured:
    they do not once the bridges are wide; docs/measurements.md, "The wetting angle's finite-size dependence").
    Returns θ at p = 0 [deg], k (in p's inverse unit: cos θ per σ-normalised pressure), the fitted angles and the
    rms residual [deg] (0 for two runs). Needs ≥ 2 distinct pressures."""
    p = np.asarray(pressure, dtype=float)
    theta = np.asarray(theta_deg, dtype=float)
    if p.shape != theta.shape or p.ndim != 1 or np.unique(p).size < 2:
        raise ValueError(f"pressure={p.tolist()} not allowed; allowed: >= 2 distinct pressures, one per angle")
    theta_p0, slope, fit = _cos_line_fit(p, theta)
    return {"theta_p0_deg": theta_p0, "slope": slope, **fit}


def plate_bridge_angle(theta_p0_deg: float, slope: float, gap: float) -> float:
    """The angle that :func:`pressure_angle_fit`'s line predicts for a plate bridge of ``gap`` (its inverse in the
    fit's pressure unit): the bridge's cylindrical menisci carry p/σ = −2 cos θ / gap, so cos θ = cos θ_p0 +
    k (−2 cos θ / gap), i.e. cos θ = cos θ_p0 / (1 + 2k/gap) [deg]."""
    if gap <= 0 or 1.0 + 2.0 * slope / gap <= 0:
        raise ValueError(f"gap={gap} not allowed with slope={slope}; allowed: gap > 0 and 1 + 2 slope/gap > 0")
    c = math.cos(math.radians(theta_p0_deg)) / (1.0 + 2.0 * slope / gap)
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _estimate_dx(x: np.ndarray) -> float:
    d, _ = cKDTree(x).query(x, k=2)
    return float(np.median(d[:, 1]))


def interface_height(
    x: np.ndarray,
    x_range: tuple[float, float],
    up_axis: int = 1,
    *,
    dx: float | None = None,
    horizontal_axis: int | None = None,
) -> float:
    """Mean height of the liquid surface over ``x_range`` along the horizontal axis.

    What it measures: the horizontal axis is cut into columns of width dx starting at
    ``x_range[0]`` (in 3D the other horizontal axis is cut likewise, from the particles' minimum);
    for every column holding a particle with ``x_range[0] <= x_h < x_range[1]`` the column's top is
    its highest particle centre + dx/2 (the top cell's upper face); the result is the mean top
    over those columns, in absolute coordinates. It reads the meniscus, not the mean liquid height:
    for Jurin's law use :func:`liquid_height_mean`. Detached drops above the surface count as
    liquid, so check :func:`clusters` first. ``dx`` defaults to the median nearest-neighbour
    distance.
    """
    x = _points("x", x)
    dim = x.shape[1]
    up = _axis("up_axis", up_axis, dim)
    hor = _horizontal_axis(up, dim, horizontal_axis)
    lo, hi = float(x_range[0]), float(x_range[1])
    if not hi > lo:
        raise ValueError(f"parameter x_range={x_range!r} not allowed; allowed: (lo, hi) with hi > lo")
    dx = _estimate_dx(x) if dx is None else _positive("dx", dx)
    sel = (x[:, hor] >= lo) & (x[:, hor] < hi)
    if not sel.any():
        raise ValueError(f"no particle in x_range={x_range!r}")
    xs = x[sel]
    cols = [np.floor((xs[:, hor] - lo) / dx).astype(np.int64)]
    for a in range(dim):
        if a not in (up, hor):
            cols.append(np.floor((xs[:, a] - xs[:, a].min()) / dx).astype(np.int64))
    _, col = np.unique(np.stack(cols, axis=1), axis=0, return_inverse=True)
    col = col.reshape(-1)
    top = np.full(col.max() + 1, -np.inf)
    np.maximum.at(top, col, xs[:, up])
    return float(np.mean(top + 0.5 * dx))


def liquid_height_mean(
    x: np.ndarray,
    x_lo: float,
    x_hi: float,
    dx: float,
    base_level: float,
    up_axis: int = 1,
    *,
    horizontal_axis: int | None = None,
    depth: float | None = None,
) -> float:
    """Mean liquid height above ``base_level`` in the gap x_lo <= x_h < x_hi, from the particle count:
    h̄ = (liquid volume above base_level in the gap) / (x_hi − x_lo) [/ depth in 3D].

    This is what the vertical force balance of capillary rise predicts exactly, h̄ = 2σcosθ/(ρ g w)
    (physics.md §8). Each particle contributes dx^dim times the fraction of its cell
    [y − dx/2, y + dx/2] above base_level, so the result is exact for lattice-filled columns
    whatever base_level (a plain count of centres above base_level when base_level falls between
    rows). In 3D the gap is a slab: ``depth`` is its extent along the third axis (default: the
    particles' extent there + dx).
    """
    x = _points("x", x)
    dx = _positive("dx", dx)
    dim = x.shape[1]
    up = _axis("up_axis", up_axis, dim)
    hor = _horizontal_axis(up, dim, horizontal_axis)
    if not x_hi > x_lo:
        raise ValueError(f"parameter x_hi={x_hi!r} not allowed; allowed: x_hi > x_lo={x_lo!r}")
    width = float(x_hi - x_lo)
    if dim == 3:
        k = ({0, 1, 2} - {up, hor}).pop()
        depth = float(np.ptp(x[:, k]) + dx) if depth is None else _positive("depth", depth)
        width *= depth
    sel = (x[:, hor] >= x_lo) & (x[:, hor] < x_hi)
    frac = np.clip((x[sel, up] + 0.5 * dx - base_level) / dx, 0.0, 1.0)
    return float(frac.sum() * dx**dim / width)
