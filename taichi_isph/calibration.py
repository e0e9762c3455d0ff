"""Measured surface tension: the Laplace slope of static drops (physics.md §3, §10–11).

The pairwise force adds a uniform cohesive bulk pressure, so the solved centre pressure of a drop is
p_c = P0 + c σ_eff / R (c = 1 in 2D, 2 in 3D) with P0 ≈ −P_v ≫ σ/R. Only the *slope* against the
curvature carries σ: fit p_c over several radii, σ_eff = slope / c. With the strengths computed for
κ = 1 (mean-field), κ = σ_eff / σ is the calibration factor stored in ``calibration.json`` and read by
``capillary.calibration_factor``.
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


def static_drop_pressure(params: SimParams, radius: float, relax_tcap: float = 2.0, average_tcap: float = 1.0,
                         progress: bool = False, max_steps: int | None = None) -> dict:
    """Centre pressure of a lattice ball of ``radius`` after relaxing; mean over ``average_tcap`` (NaN if
    ``max_steps`` ends the run before then)."""
    from .simulation import Observer, Simulation

    centre = np.asarray(params.domain_hi) / 2.0
    x = geometry.ball(centre, radius, params.dx)
    sim = Simulation(params, x, np.full(len(x), LIQUID, np.int32))
    tcap = math.sqrt(params.rho0 * radius**3 / params.sigma)
    samples, umax = [], []

    def sample(s):
        if s.t >= relax_tcap * tcap:
            st = s.state()
            xl = st["x"]
            r = np.linalg.norm(xl - xl.mean(axis=0), axis=1)
            samples.append(st["p"][r < 0.5 * radius].mean())
            umax.append(s.timestep.vmax)

    sim.run((relax_tcap + average_tcap) * tcap, [Observer(0.05 * tcap, sample)], progress=progress,
            max_steps=max_steps)
    nan = float("nan")
    return {"radius": radius, "p_centre": float(np.mean(samples)) if samples else nan,
            "p_std": float(np.std(samples)) if samples else nan, "umax": float(np.mean(umax)) if umax else nan,
            "steps": sim.steps, "n": sim.n, "wall_time_s": sim.wall_time}


def laplace_factor(dim: int) -> float:
    """c in Laplace's Δp = c σ / R: 1 for a disc (2D), 2 for a sphere (3D)."""
    return 1.0 if dim == 2 else 2.0


def laplace_fit(radii, p_centre, dim: int) -> dict:
    """Least-squares p_c = P0 + c σ_eff / R; returns σ_eff, P0 and the rms residual [Pa]."""
    c = laplace_factor(dim)
    if not np.all(np.isfinite(np.asarray(p_centre, float))):  # a run stopped before sampling (max_steps)
        return {"P0": float("nan"), "sigma_eff": float("nan"), "rms_residual_pa": float("nan")}
    curv = c / np.asarray(radii, float)
    A = np.stack([np.ones_like(curv), curv], axis=1)
    coef, *_ = np.linalg.lstsq(A, np.asarray(p_centre, float), rcond=None)
    res = np.asarray(p_centre) - A @ coef
    return {"P0": float(coef[0]), "sigma_eff": float(coef[1]), "rms_residual_pa": float(np.sqrt(np.mean(res**2)))}


def measure_sigma(dim: int, profile: str, rc_over_dx: float, h_over_dx: float, radii_over_dx, dx: float = 1e-5,
                  kappa: float = 1.0, progress: bool = False, relax_tcap: float = 2.0, average_tcap: float = 1.0,
                  max_steps: int | None = None, **kw) -> dict:
    """Laplace-slope σ_eff for drops of the given radii (in dx), with strengths set for ``kappa`` (``kw``: more
    ``drop_params``, e.g. ``sigma``, ``mu``)."""
    runs = []
    for rr in radii_over_dx:
        R = rr * dx
        p = drop_params(dim, R, dx, profile=profile, rc_over_dx=rc_over_dx, h_over_dx=h_over_dx, kappa=kappa, **kw)
        runs.append(static_drop_pressure(p, R, relax_tcap, average_tcap, progress, max_steps))
    fit = laplace_fit([r["radius"] for r in runs], [r["p_centre"] for r in runs], dim)
    sigma_in = p.sigma  # the σ the strengths were set for (an override in kw included)
    return {"dim": dim, "profile": profile, "rc_over_dx": rc_over_dx, "h_over_dx": h_over_dx, "kappa_in": kappa,
            "sigma_in": sigma_in, "runs": runs, **fit, "sigma_ratio": fit["sigma_eff"] / sigma_in}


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
