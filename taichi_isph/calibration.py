"""Measured surface tension: the Laplace slope of static drops and bubbles, and the planar σ (physics.md §3, §10–11).

The pairwise force adds a uniform cohesive bulk pressure, so the solved centre pressure of a drop is
p_c = P0 + c σ_eff / R (c = 1 in 2D, 2 in 3D) with P0 ≈ −P_v ≫ σ/R, and the liquid around a bubble (a void)
is at P0 − c σ_eff / R. Only the *slope* against the signed curvature carries σ: fit p over several radii,
σ_eff = slope / c. With the strengths computed for κ = 1 (mean-field), κ = σ_eff / σ is the calibration factor
stored in ``calibration.json`` and read by ``capillary.calibration_factor``.

Why both signs: an interface r_c thick has a Tolman-like correction odd in the curvature (Tolman 1949,
J. Chem. Phys. 17, 333: σ(R) = σ_∞ (1 − 2δ/R + …) for a drop, the opposite sign for a bubble). Measured in 2D
(docs/measurements.md, 2026-12-23): over R = 21–28 dx drops read 1.011 and bubbles 1.045 of the σ that drops
alone had calibrated, and the planar interface's mechanical σ (:func:`planar_sigma`, Kirkwood & Buff 1949,
J. Chem. Phys. 17, 338) 1.041. A fit over both signs cancels the odd term; the flat slab verifies it. In 3D a
spherical bubble's periodic box is too large to afford, so the two signs are liquid cylinders and cylindrical
voids periodic along their axis (:func:`static_cylinder_pressure`, Δp = σ/R): 3D pair sums on an interface
curved one way.
"""

import json
import math
from pathlib import Path

import numpy as np

from . import geometry
from .params import SimParams
from .particles import LIQUID

TABLE = Path(__file__).with_name("calibration.json")


def drop_params(dim: int, radius: float, dx: float, **kw) -> SimParams:
    """Parameters of a free drop of ``radius`` [m] centred in a box 4R wide, no gravity."""
    span = 4.0 * radius + 16.0 * dx
    base = dict(dim=dim, dx=dx, sigma=0.072, mu=0.02, gravity=(0.0,) * dim, domain_lo=(0.0,) * dim,
                domain_hi=(span,) * dim, periodic=(False,) * dim)
    base.update(kw)
    return SimParams(**base)


def bubble_params(dim: int, radius: float, dx: float, span: float | None = None, **kw) -> SimParams:
    """Parameters of a bubble (a void) of ``radius`` [m] in a periodic liquid box ``span`` wide (default 4R + 16 dx,
    rounded up to whole lattice cells), no gravity."""
    span = math.ceil((span or 4.0 * radius + 16.0 * dx) / dx - 1e-9) * dx
    return drop_params(dim, radius, dx, **{"domain_hi": (span,) * dim, "periodic": (True,) * dim, **kw})


CYLINDER_LENGTH_DX = 14  # a cylinder's periodic length along z: > 2 r_c (6 dx), no particle meets its own image


def cylinder_params(radius: float, dx: float, bubble: bool = False, length_dx: int = CYLINDER_LENGTH_DX,
                    **kw) -> SimParams:
    """3D parameters of a liquid cylinder (``bubble``: a cylindrical void in liquid) of ``radius`` [m] along z,
    periodic along z over ``length_dx``; across it the box of :func:`drop_params` (a rod) or a periodic box
    2R + 34 dx wide (a void: with r_c = 6 dx the probe's liquid lies farther than R + 9 dx from the axis, 8 dx
    of it)."""
    if bubble:
        span = math.ceil((2.0 * radius + 34.0 * dx) / dx - 1e-9) * dx
        cross, periodic = (span, span), (True, True)
    else:
        cross, periodic = drop_params(2, radius, dx).domain_hi, (False, False)
    return drop_params(3, radius, dx, **{"domain_hi": (*cross, length_dx * dx), "periodic": (*periodic, True), **kw})


def static_drop_pressure(params: SimParams, radius: float, relax_tcap: float = 2.0, average_tcap: float = 1.0,
                         progress: bool = False, max_steps: int | None = None) -> dict:
    """Centre pressure of a lattice ball of ``radius`` after relaxing; mean over ``average_tcap`` (NaN if
    ``max_steps`` ends the run before then). The probe is the liquid within R/2 of the centre of mass."""
    x = geometry.ball(np.asarray(params.domain_hi) / 2.0, radius, params.dx)
    return _static_pressure(params, x, radius, _core_probe(radius, params.dim), relax_tcap, average_tcap, progress,
                            max_steps)


def static_bubble_pressure(params: SimParams, radius: float, relax_tcap: float = 2.0, average_tcap: float = 1.0,
                           progress: bool = False, max_steps: int | None = None) -> dict:
    """Pressure of the liquid around a bubble of ``radius`` in a periodic box (``bubble_params``): the lattice
    with a ball cut out, relaxed as :func:`static_drop_pressure`; the probe is the far liquid (:func:`_far_probe`),
    where it is flat. Returned as ``p_centre`` too, so that drops and bubbles fit alike (``laplace_fit`` with the
    bubble's radius negative)."""
    x, centre = _lattice_cut(params, radius, params.dim, inside=False)
    return _static_pressure(params, x, radius, _far_probe(params, radius, centre), relax_tcap, average_tcap,
                            progress, max_steps)


def cylinder_points(params: SimParams, radius: float, bubble: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The lattice points of :func:`cylinder_params`' box within (a rod) or beyond (a void) ``radius`` of the box's
    axis along z, and that axis's (x, y)."""
    return _lattice_cut(params, radius, 2, inside=not bubble)


def static_cylinder_pressure(params: SimParams, radius: float, bubble: bool = False, relax_tcap: float = 0.4,
                             average_tcap: float = 0.2, progress: bool = False, max_steps: int | None = None) -> dict:
    """The Laplace pressure of a cylinder (``cylinder_params``), Δp = σ/R: 3D pair sums on an interface curved in
    one direction only. The probes are those of :func:`static_drop_pressure` (a rod) and
    :func:`static_bubble_pressure` (a void) in the (x, y) cross-section."""
    x, axis = cylinder_points(params, radius, bubble)
    probe = _far_probe(params, radius, axis) if bubble else _core_probe(radius, 2)
    return _static_pressure(params, x, radius, probe, relax_tcap, average_tcap, progress, max_steps)


def _lattice_cut(params: SimParams, radius: float, n_axes: int, inside: bool) -> tuple[np.ndarray, np.ndarray]:
    """The lattice of the box of ``params`` cut at ``radius`` from its centre, the distance taken over the first
    ``n_axes`` axes (all: a ball; two: a cylinder along z): the points within it (``inside``) or beyond, and that
    centre."""
    lo = np.asarray(params.domain_lo, float)
    hi = np.asarray(params.domain_hi, float)
    centre = (lo + 0.5 * (hi - lo))[:n_axes]
    grid = geometry.lattice_box(lo, hi, params.dx)
    within = np.linalg.norm(grid[:, :n_axes] - centre, axis=1) < radius
    return (grid[within] if inside else grid[~within]), centre


def _core_probe(radius: float, n_axes: int):
    """The liquid within R/2 of its centre of mass over the first ``n_axes`` axes (a drop's or a rod's core)."""
    def probe(xl):
        core = xl[:, :n_axes]
        return np.linalg.norm(core - core.mean(axis=0), axis=1) < 0.5 * radius
    return probe


def _far_probe(params: SimParams, radius: float, centre: np.ndarray):
    """The liquid farther than R + max(r_c, 2h) + 3 dx from ``centre`` (minimum image over its axes): a void's
    flat far field."""
    n = len(centre)
    span = (np.asarray(params.domain_hi, float) - np.asarray(params.domain_lo, float))[:n]
    far = radius + max(params.rc, 2.0 * params.h) + 3.0 * params.dx

    def probe(xl):
        d = xl[:, :n] - centre
        d -= span * np.round(d / span)
        return np.linalg.norm(d, axis=1) > far
    return probe


def _static_pressure(params, x, radius, probe, relax_tcap, average_tcap, progress, max_steps) -> dict:
    from .simulation import Observer, Simulation

    sim = Simulation(params, x, np.full(len(x), LIQUID, np.int32))
    tcap = math.sqrt(params.rho0 * radius**3 / params.sigma)
    samples, umax = [], []

    def sample(s):
        if s.t >= relax_tcap * tcap:
            st = s.state()
            samples.append(st["p"][probe(st["x"])].mean())
            umax.append(s.timestep.vmax)

    sim.run((relax_tcap + average_tcap) * tcap, [Observer(0.05 * tcap, sample)], progress=progress,
            max_steps=max_steps)
    nan = float("nan")
    return {"radius": radius, "p_centre": float(np.mean(samples)) if samples else nan,
            "p_std": float(np.std(samples)) if samples else nan, "umax": float(np.mean(umax)) if umax else nan,
            "steps": sim.steps, "n": sim.n, "wall_time_s": sim.wall_time}


def kirkwood_buff_sigma(sim, normal_axis: int | None = None, state: dict | None = None) -> dict:
    """Mechanical σ of the planar interfaces of a slab periodic along every axis but ``normal_axis`` (default the
    last): σ = 1/(2 A) Σ_{i<j} [r_n F_n − Σ_t r_t F_t / (d − 1)]_ij (Kirkwood & Buff 1949, J. Chem. Phys. 17, 338;
    two interfaces, A the tangential area, per unit depth in 2D), from the engine's central pair forces at rest: the
    pairwise force (eq. 3, s_ll) and the symmetric pressure gradient's pairs m² (p_i/ρ² + p_j/ρ²) |∇W| (paper eq. 2).
    The two parts are returned too: the pressure pairs lower σ (physics.md §11). NumPy, from ``state`` (default
    ``sim.state()``)."""
    from scipy.spatial import cKDTree

    sp = sim.params
    dim, n_ax = sp.dim, (sp.dim - 1 if normal_axis is None else normal_axis)
    lo, hi = np.asarray(sp.domain_lo, float), np.asarray(sp.domain_hi, float)
    span = hi - lo
    if sp.periodic[n_ax] or not all(sp.periodic[a] for a in range(dim) if a != n_ax):
        raise ValueError(f"kirkwood_buff_sigma needs a slab periodic along every axis but {n_ax}; got "
                         f"periodic={tuple(sp.periodic)}")
    st = sim.state() if state is None else state
    x, p = st["x"] - lo, st["p"]
    box = np.where(np.asarray(sp.periodic), span, 1e6 * span.max())  # no wrap along the normal
    pairs = cKDTree(x, boxsize=box).query_pairs(max(sp.rc, 2.0 * sp.h), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    r = x[i] - x[j]
    r -= np.where(np.asarray(sp.periodic), span, 0.0) * np.round(r / span)
    f_pair, f_pres = central_pair_forces(sp, sim.strengths.s_ll, np.linalg.norm(r, axis=1), p[i] + p[j])
    area = float(np.prod([span[a] for a in range(dim) if a != n_ax]))
    tang = [a for a in range(dim) if a != n_ax]
    aniso = r[:, n_ax] ** 2 - (r[:, tang] ** 2).sum(axis=1) / (dim - 1)
    part = {k: float((f * aniso).sum() / (2.0 * area)) for k, f in (("pair", f_pair), ("pressure", f_pres))}
    return {"sigma": part["pair"] + part["pressure"], "sigma_pair": part["pair"], "sigma_pressure": part["pressure"]}


def central_pair_forces(sp: SimParams, strength: float, d: np.ndarray, p_sum: np.ndarray) -> tuple:
    """The engine's central pair forces at distances ``d`` [m], as f with F_ij = f r_ij on i (positive: repulsive):
    the pairwise force (eq. 3) of ``strength`` (s_ll or s_sl) and the symmetric pressure gradient's pair
    −m² (p_i + p_j)/ρ0² W'(d)/d (paper eq. 2; ``p_sum`` = p_i + p_j). NumPy, for the diagnostics that sum them."""
    from . import kernels
    from .capillary import get_profile

    q = np.maximum(d / sp.rc, 1e-9)
    f_pair = np.where(d < sp.rc, strength * get_profile(sp.profile).shape(np.minimum(q, 1.0)) / q / sp.rc, 0.0)
    f_pres = np.where(d < 2.0 * sp.h,
                      -sp.mass**2 / sp.rho0**2 * p_sum * kernels.dw_dr_np(d, sp.h, sp.dim) / np.maximum(d, 1e-30), 0.0)
    return f_pair, f_pres


def slab_params(dim: int, width: float, thickness: float, dx: float, **kw) -> SimParams:
    """A liquid slab ``thickness`` [m] thick, periodic across ``width`` [m] along the other axes, no gravity."""
    span = (math.ceil(width / dx) * dx,) * (dim - 1) + (thickness + 40.0 * dx,)  # 20 dx of room on either side
    return drop_params(dim, 0.5 * thickness, dx, **{"domain_hi": span, "periodic": (True,) * (dim - 1) + (False,),
                                                     **kw})


def planar_sigma(params: SimParams, thickness: float, relax_tcap: float = 2.0, average_tcap: float = 1.0,
                 progress: bool = False, max_steps: int | None = None) -> dict:
    """The planar interface's σ: a lattice slab (``slab_params``) relaxed for ``relax_tcap`` capillary times of
    R = thickness/2, then :func:`kirkwood_buff_sigma` and the bulk pressure (the middle half) sampled every
    0.1 t_cap over ``average_tcap``. A flat interface has no curvature correction: the σ that Jurin's law and
    Young's relation use."""
    from .simulation import Observer, Simulation

    lo, hi = np.array(params.domain_lo, float), np.array(params.domain_hi, float)
    lo[-1] = 0.5 * (hi[-1] + lo[-1] - thickness)  # the slab centred across the normal axis
    hi[-1] = lo[-1] + thickness
    x = geometry.lattice_box(lo, hi, params.dx)
    sim = Simulation(params, x, np.full(len(x), LIQUID, np.int32))
    tcap = math.sqrt(params.rho0 * (0.5 * thickness) ** 3 / params.sigma)
    samples = []

    def sample(s):
        if s.t >= relax_tcap * tcap:
            st = s.state()
            kb = kirkwood_buff_sigma(s, state=st)
            z = st["x"][:, -1]
            kb["p_bulk"] = float(st["p"][np.abs(z - z.mean()) < 0.25 * thickness].mean())
            samples.append(kb)

    sim.run((relax_tcap + average_tcap) * tcap, [Observer(0.1 * tcap, sample)], progress=progress,
            max_steps=max_steps)
    keys = ("sigma", "sigma_pair", "sigma_pressure", "p_bulk")
    out = {k: float(np.mean([a[k] for a in samples])) if samples else float("nan") for k in keys}
    out["sigma_std"] = float(np.std([a["sigma"] for a in samples])) if samples else float("nan")
    return {**out, "thickness": thickness, "steps": sim.steps, "n": sim.n, "wall_time_s": sim.wall_time}


# shape: (sign of its curvature, Laplace factor c in Δp = c σ / R for dim = 2 and 3)
SHAPES = {"drop": (1.0, (1.0, 2.0)), "bubble": (-1.0, (1.0, 2.0)),
          "cylinder": (1.0, (None, 1.0)), "cylinder_bubble": (-1.0, (None, 1.0))}


def _shape(shape: str) -> tuple:
    if shape not in SHAPES:
        raise ValueError(f"shape={shape!r}: allowed {', '.join(map(repr, SHAPES))}")
    return SHAPES[shape]


def curvature_sign(shape: str) -> float:
    """+1 for a drop or a liquid cylinder (convex), −1 for a bubble or a cylindrical void (concave): the sign of its
    curvature in the Laplace fit."""
    return _shape(shape)[0]


def laplace_factor(dim: int, shape: str = "drop") -> float:
    """c in Laplace's Δp = c σ / R: 1 for a disc (2D) and a cylinder (3D), 2 for a sphere (3D)."""
    c = _shape(shape)[1][dim - 2]
    if c is None:
        raise ValueError(f"shape={shape!r} needs dim=3; got dim={dim}")
    return c


def laplace_fit(radii, p_centre, dim: int, factors=None) -> dict:
    """Least-squares p_c = P0 + c σ_eff / R (``radii`` signed by the curvature; c per run in ``factors``, default
    ``laplace_factor(dim)``); returns σ_eff, P0 and the rms residual [Pa]."""
    c = laplace_factor(dim) if factors is None else np.asarray(factors, float)
    if not np.all(np.isfinite(np.asarray(p_centre, float))):  # a run stopped before sampling (max_steps)
        return {"P0": float("nan"), "sigma_eff": float("nan"), "rms_residual_pa": float("nan")}
    curv = c / np.asarray(radii, float)
    A = np.stack([np.ones_like(curv), curv], axis=1)
    coef, *_ = np.linalg.lstsq(A, np.asarray(p_centre, float), rcond=None)
    res = np.asarray(p_centre) - A @ coef
    return {"P0": float(coef[0]), "sigma_eff": float(coef[1]), "rms_residual_pa": float(np.sqrt(np.mean(res**2)))}


def static_pressure(shape: str, dim: int, radius: float, dx: float, relax_tcap: float, average_tcap: float,
                    progress: bool = False, max_steps: int | None = None, **kw) -> dict:
    """One Laplace run of ``shape`` (:data:`SHAPES`) and ``radius`` [m]; ``kw``: more ``drop_params``."""
    laplace_factor(dim, shape)  # rejects an unknown shape, or a cylinder in 2D, before any run
    args = (relax_tcap, average_tcap, progress, max_steps)
    if shape == "drop":
        return static_drop_pressure(drop_params(dim, radius, dx, **kw), radius, *args)
    if shape == "bubble":
        return static_bubble_pressure(bubble_params(dim, radius, dx, **kw), radius, *args)
    bubble = shape == "cylinder_bubble"
    return static_cylinder_pressure(cylinder_params(radius, dx, bubble, **kw), radius, bubble, *args)


def measure_sigma(dim: int, profile: str, rc_over_dx: float, h_over_dx: float, radii_over_dx, dx: float = 1e-5,
                  kappa: float = 1.0, progress: bool = False, relax_tcap: float = 2.0, average_tcap: float = 1.0,
                  max_steps: int | None = None, shapes=("drop",), **kw) -> dict:
    """Laplace-slope σ_eff for drops and/or bubbles (``shapes``) of the given radii (in dx), with strengths set
    for ``kappa`` (``kw``: more ``drop_params``, e.g. ``sigma``, ``mu``). One fit over the signed curvature: a
    bubble's run carries ``shape`` "bubble" and enters with its radius negative."""
    for shape in shapes:
        laplace_factor(dim, shape)  # rejects a bad shape before any run
    kw = dict(profile=profile, rc_over_dx=rc_over_dx, h_over_dx=h_over_dx, kappa=kappa, **kw)
    runs = [{"shape": shape, **static_pressure(shape, dim, rr * dx, dx, relax_tcap, average_tcap, progress,
                                               max_steps, **kw)}
            for shape in shapes for rr in radii_over_dx]
    return {"dim": dim, "profile": profile, "rc_over_dx": rc_over_dx, "h_over_dx": h_over_dx, "kappa_in": kappa,
            **fit_runs(runs, dim, drop_params(dim, dx, dx, **kw).sigma)}


def fit_runs(runs: list[dict], dim: int, sigma_in: float) -> dict:
    """One Laplace fit over runs of :func:`static_pressure` (each with its ``shape``) against the signed curvature;
    ``sigma_in``: the σ the strengths were set for. Returns the runs, the fit and σ_eff / σ_in."""
    fit = laplace_fit([curvature_sign(r["shape"]) * r["radius"] for r in runs],
                      [r["p_centre"] for r in runs], dim, [laplace_factor(dim, r["shape"]) for r in runs])
    return {"sigma_in": sigma_in, "runs": runs, **fit, "sigma_ratio": fit["sigma_eff"] / sigma_in}


def load_table(path: Path = TABLE) -> dict[tuple[str, int, float, float], float]:
    if not path.exists():
        return {}
    rows = json.loads(path.read_text())["entries"]
    return {_key(r): r["kappa"] for r in rows}


def _key(row: dict) -> tuple[str, int, float, float]:
    """A table row's (profile, dim, r_c/dx, h/dx), the ratios rounded as the lookups round them."""
    return row["profile"], row["dim"], round(row["rc_over_dx"], 3), round(row["h_over_dx"], 3)


def calibrated_bulk_pressure(profile: str, dim: int, rc_over_dx: float, h_over_dx: float,
                             path: Path = TABLE) -> float | None:
    """The bulk pressure P0 [Pa] of the calibration's Laplace fit at the calibrated strengths. The entry's fit
    was made with the mean-field strengths (κ = 1), and P0 is the pairwise force's virial, linear in s_ll, so at
    s_ll / κ it is P0_pa / κ (measured 2026-12-21: 22,554 Pa from the table against 22,555–22,557 Pa fitted to
    drops of R = 20–30 dx at the calibrated strengths, 2D). It holds for the calibration's σ and dx
    (``drop_params``' defaults) and scales as σ / dx. A drop's own σ is then R (p_c − P0) / c."""
    if not path.exists():
        return None
    key = _key({"profile": profile, "dim": dim, "rc_over_dx": rc_over_dx, "h_over_dx": h_over_dx})
    for r in json.loads(path.read_text())["entries"]:
        if _key(r) == key:
            return r["P0_pa"] / r["kappa"]
    return None


def load_wetting(path: Path = TABLE) -> dict[tuple[str, int, float, float, str], list[tuple[float, float]]]:
    """Measured (β, θ) points per (profile, dim, r_c/dx, h/dx, wall pressure) from tools/calibrate_wetting.py
    (an entry without ``wall_pressure`` was measured with the solved walls)."""
    if not path.exists():
        return {}
    rows = json.loads(path.read_text()).get("wetting", [])
    return {(*_key(r), r.get("wall_pressure", "solved")):
            [(p["beta"], p["theta_measured"]) for p in r["points"] if not p["lifted_off"]] for r in rows}
