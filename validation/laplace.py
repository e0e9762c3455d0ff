"""Laplace's law for free static drops and bubbles, 2D and 3D, and the planar interface's σ (physics.md §3, §8,
§10–11).

A lattice disc (2D) or ball (3D) of radius R relaxes with no gravity. Its solved centre pressure is
p_c = P0 + c σ/R (c = 1 in 2D, 2 in 3D), where P0 ≫ σ/R is the cohesive virial of the pairwise force that
the pressure solve absorbs (≈ 18.8 σ/r_c in 2D with the calibrated strengths), so only pressure
*differences* carry σ: the slope of p_c against the curvature c/R over several radii. Around a bubble (a void
in a periodic box) the liquid is at P0 − c σ/R: the same law on a concave interface, the shape of a liquid
bridge's neck and of a meniscus. The planar variant measures σ of a flat slab mechanically (Kirkwood & Buff
1949, J. Chem. Phys. 17, 338; ``calibration.planar_sigma``): no curvature at all. The engine's s_ll is calibrated
from the slope over drops and bubbles ≥ 3 r_c in 2D (R = ±20, ±25, ±30 dx) and, in 3D, over liquid cylinders and
cylindrical voids of R = ±18, ±22, ±26 dx (c = 1; periodic along their axis: 3D pair sums on an interface curved one
way; ``taichi_isph/calibration.json``, ``tools/calibrate_sigma.py``). This case verifies σ on *other* radii over
the ranges that the engine-core issue names (2D: 10–30 dx, 3D: 6–12 dx), for drops and (2D) bubbles, on the
flat slab (2D and 3D), and at the paper tier on large 3D drops (R = 16, 20, 24 dx) and 3D cylinders and voids of
those radii, and reports, per drop or bubble, ±R (p − P0)/(c σ) against the calibration's P0, and the spurious
currents as a capillary number μ|u|max/σ.

Reference: P.-S. Laplace (1806), Traité de mécanique céleste, Supplément au dixième livre; T. Young (1805),
Phil. Trans. R. Soc. Lond. 95, 65. Nair & Pöschel (2017, EPJ Web Conf. 140, 09003, §2) state that the
calibrated pairwise force must give "accurate Laplace pressure jump across interfaces"; they show no test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from validation import _common as cm
from validation.protocol import Tolerance

NAME = "laplace"
REFERENCE = (
    "P.-S. Laplace (1806), Traité de mécanique céleste, suppl. au livre X; T. Young (1805), Phil. Trans. R. Soc. "
    "Lond. 95, 65; the calibration the paper asks for: Nair & Pöschel (2017), EPJ Web Conf. 140, 09003, §2"
)

ASSUMPTIONS = [
    "Liquid: σ = 0.072 N/m, ρ = 1000 kg/m³, μ = 0.02 Pa s (calibration.drop_params, the calibration's own "
    "liquid; the viscosity damps the lattice's relaxation within ~1 capillary time), dx = 10 μm; the drop sits in "
    "a box 4R + 16 dx wide, no gravity.",
    "Profile: the engine default (smooth well, r_c = 6 dx, h = 2 dx) with the strengths from calibration.json "
    "(κ = σ_eff/σ_mean-field measured on other radii; here only verified).",
    "Radii: 2D R = 10, 15, 21, 24, 28 dx and 3D R = 6, 8, 12 dx, chosen to span the issue's ranges without the "
    "calibration's radii; sigma_ratio_large is the slope over the 2D radii ≥ 21 dx (≥ 3.5 r_c), where the drop "
    "has a flat bulk. The 3D calibration's cylinders are 18–26 dx (3–4.3 r_c); the issue's 3D range (1–2 r_c) has "
    "no flat bulk, so the ci 3D check measures how far such drops are from the planar σ; the paper tier adds "
    "3d_large (spheres of R = 16, 20, 24 dx) and 3d_cylinder / 3d_cylinder_bubble (the same radii), the calibration "
    "checked on other radii of its own regime.",
    "Centre pressure: the mean pressure of the particles within R/2 of the centre of mass, averaged over "
    "t = 2–3 t_cap (t_cap = √(ρR³/σ)), sampled every 0.05 t_cap; 3d_large over 0.4–0.6 t_cap (3D drops settle "
    "within 0.25 t_cap: R = 18 dx reads the same to 0.02 % both ways). A drop of R ≲ 2.5 r_c has no flat bulk, "
    "and there the value depends on the probe (docs/measurements.md, 2026-12-21).",
    "P0 for the per-drop ratios: calibration.json's bulk pressure (its fit's intercept, P0_pa/κ at the "
    "calibrated strengths), i.e. a pressure difference against the calibration's drops.",
    "Bubbles (2D): a void of radius R cut from the lattice of a periodic box 4R + 16 dx wide; the liquid's "
    "pressure is the mean over the particles farther than R + r_c + 3 dx from the box centre (minimum image), "
    "sampled as for the drops. The ratio R (P0 − p)/σ uses the same P0.",
    "Planar (2D): a slab 76 dx wide (periodic) and 40 dx thick, relaxed 2 t_cap of R = 20 dx and sampled every "
    "0.1 t_cap over 1 t_cap; σ = Σ over pairs of the pairwise and pressure-pair forces' anisotropic virial / (2 × "
    "width) (``calibration.kirkwood_buff_sigma``); the same to 1e-5 at 120 × 60 dx. Planar (3D): a slab 24² dx "
    "(periodic) × 36 dx, relaxed 0.4 t_cap of R = 18 dx and sampled over 0.2 t_cap (the same to 1e-4 at 30² × 40 dx).",
    "Cylinders (3D, paper tier): a lattice cylinder of radius R (or a cylindrical void in a periodic box 2R + 34 dx "
    "wide), periodic along its axis over 14 dx (> 2 r_c; at R = 18 dx 20 dx gives the same pressure to 0.4 Pa of the "
    "202 Pa jump), relaxed 0.4 t_cap and sampled over 0.2 t_cap, probed as the drops and bubbles in its cross-section; "
    "Δp = σ/R (c = 1).",
]

_DX = 1e-5  # the calibration's spacing (calibration.drop_params; its σ = 0.072 N/m comes back as sigma_in)


@dataclass(frozen=True)
class Params:
    dim: int = 2  # 2 or 3
    shape: str = "drop"  # "drop", "bubble" (a void in a periodic box), "cylinder" / "cylinder_bubble" (3D) or "slab"
    radii_dx: tuple = (10, 15, 21, 24, 28)  # drop / bubble radii [dx]
    slab_dx: tuple = (76, 40)  # the slab's periodic width and thickness [dx]
    large_from_dx: float = 21.0  # sigma_ratio_large: the slope over radii >= this [dx] (2D only)
    relax_tcap: float = 2.0  # relaxation before sampling [t_cap]
    average_tcap: float = 1.0  # sampling window [t_cap]
    mu: float = 0.02  # [Pa s]
    profile: str = "smooth"
    max_steps: int = 0  # stop each drop after this many steps (0: no limit; the ci build check only)

    def __post_init__(self):
        from taichi_isph.calibration import SHAPES  # shape: (curvature sign, Laplace factor per dim; None: no such)

        radii = tuple(self.radii_dx) if isinstance(self.radii_dx, list | tuple) else ()
        checks = [
            ("dim", self.dim in (2, 3), "2 or 3"),
            ("shape", self.shape == "slab" or (self.shape in SHAPES and self.dim in (2, 3)
                                                and SHAPES[self.shape][1][self.dim - 2] is not None),
             f"one of {', '.join(map(repr, (*SHAPES, 'slab')))} (a cylinder in 3D only)"),
            ("slab_dx", isinstance(self.slab_dx, list | tuple) and len(self.slab_dx) == 2
             and all(isinstance(v, int) and v >= 24 for v in self.slab_dx), "two integers >= 24 (width, thickness)"),
            ("radii_dx", len(radii) >= 3 and all(isinstance(r, int | float) and 3 <= r <= 60 for r in radii)
             and len(set(radii)) == len(radii), "at least 3 distinct radii, each 3 <= R/dx <= 60"),
            ("large_from_dx", self.large_from_dx > 0, "large_from_dx > 0"),
            ("relax_tcap", self.relax_tcap > 0, "relax_tcap > 0"),
            ("average_tcap", self.average_tcap >= 0.1, "average_tcap >= 0.1"),
            ("mu", self.mu > 0, "mu > 0"),
            ("profile", self.profile in ("smooth", "cosine"), "'smooth' or 'cosine'"),
            ("max_steps", isinstance(self.max_steps, int) and self.max_steps >= 0, "an integer >= 0"),
        ]
        cm.check_params(self, checks)


TIERS = {
    "smoke": {"relax_tcap": 0.2, "average_tcap": 0.2},
    "ci": {},
    "paper": {"average_tcap": 2.0},
}
_PLANAR_3D = {"label": "3d_planar", "dim": 3, "shape": "slab", "slab_dx": (24, 36), "relax_tcap": 0.4,
              "average_tcap": 0.2}
VARIANTS = {
    "smoke": [{"label": "2d", "dim": 2, "radii_dx": (6, 8, 10)}, {"label": "3d", "dim": 3, "radii_dx": (4, 5, 6)},
              {"label": "2d_bubble", "dim": 2, "shape": "bubble", "radii_dx": (6, 8, 10)},
              {"label": "2d_planar", "dim": 2, "shape": "slab", "slab_dx": (24, 24)}],
    "ci": [{"label": "2d", "dim": 2}, {"label": "3d", "dim": 3, "radii_dx": (6, 8, 12)},
           {"label": "2d_bubble", "dim": 2, "shape": "bubble"}, {"label": "2d_planar", "dim": 2, "shape": "slab"},
           _PLANAR_3D],
    "paper": [{"label": "2d", "dim": 2, "radii_dx": (10, 12, 15, 18, 21, 24, 28, 35)},
              {"label": "2d_bubble", "dim": 2, "shape": "bubble", "radii_dx": (10, 12, 15, 18, 21, 24, 28, 35)},
              {"label": "2d_planar", "dim": 2, "shape": "slab", "slab_dx": (120, 60)},
              {"label": "3d", "dim": 3, "radii_dx": (6, 8, 10, 12, 14)},
              {"label": "3d_large", "dim": 3, "radii_dx": (16, 20, 24), "relax_tcap": 0.4, "average_tcap": 0.2},
              {"label": "3d_cylinder", "dim": 3, "shape": "cylinder", "radii_dx": (16, 20, 24), "relax_tcap": 0.4,
               "average_tcap": 0.2},
              {"label": "3d_cylinder_bubble", "dim": 3, "shape": "cylinder_bubble", "radii_dx": (16, 20, 24),
               "relax_tcap": 0.4, "average_tcap": 0.2},
              _PLANAR_3D],
}


def _profile_sizes(p: Params) -> tuple[float, float]:
    from taichi_isph.capillary import get_profile

    prof = get_profile(p.profile)
    return prof.recommended_rc_over_dx, prof.recommended_h_over_dx


def simulate(params: Params, outdir: Path, arch_info) -> dict:
    from taichi_isph import calibration, capillary

    rc, h = _profile_sizes(params)
    kappa = capillary.calibration_factor(params.profile, params.dim, rc, h)
    if kappa is None:
        raise ValueError(f"no measured σ calibration for ({params.profile}, {params.dim}D, r_c = {rc} dx, "
                         f"h = {h} dx): run tools/calibrate_sigma.py")
    p0 = calibration.calibrated_bulk_pressure(params.profile, params.dim, rc, h)
    if params.shape == "slab":
        return _planar(params, rc, h, kappa, p0)
    res = calibration.measure_sigma(params.dim, params.profile, rc, h, params.radii_dx, dx=_DX, kappa=kappa,
                                    relax_tcap=params.relax_tcap, average_tcap=params.average_tcap, mu=params.mu,
                                    max_steps=params.max_steps or None, shapes=(params.shape,))
    runs = res["runs"]
    c = calibration.laplace_factor(params.dim, params.shape)
    sign = calibration.curvature_sign(params.shape)  # a bubble's curvature is negative
    sigma = res["sigma_in"]
    radii = [r["radius"] for r in runs]
    metrics = {"sigma_ratio": res["sigma_ratio"], "P0_pa": res["P0"], "fit_rms_pa": res["rms_residual_pa"],
               "spurious_ca": max(r["umax"] for r in runs) * params.mu / sigma, "kappa": kappa}
    large = [r for rr, r in zip(params.radii_dx, runs, strict=True) if rr in _large_radii(params)]
    if len(large) >= 3:
        fit = calibration.laplace_fit([sign * r["radius"] for r in large], [r["p_centre"] for r in large], 2)
        metrics["sigma_ratio_large"] = fit["sigma_eff"] / sigma
    ratios = [sign * r["radius"] * (r["p_centre"] - p0) / (c * sigma) if p0 is not None else float("nan")
              for r in runs]
    for rr, q in zip(params.radii_dx, ratios, strict=True):
        metrics[f"laplace_ratio_R{int(round(rr))}"] = q
    series = {"shape": params.shape, "radius_dx": [r / _DX for r in radii],
              "p_centre_pa": [r["p_centre"] for r in runs], "p_std_pa": [r["p_std"] for r in runs],
              "laplace_ratio": ratios, "umax": [r["umax"] for r in runs], "steps": [r["steps"] for r in runs],
              "n": [r["n"] for r in runs], "P0_calibration_pa": p0, "sigma": sigma, "c": c}
    return {"metrics": metrics, "series": series}


def _planar(params: Params, rc: float, h: float, kappa: float, p0: float | None) -> dict:
    from taichi_isph import calibration

    width, thick = (k * _DX for k in params.slab_dx)
    sp = calibration.slab_params(params.dim, width, thick, _DX, profile=params.profile, rc_over_dx=rc,
                                 h_over_dx=h, kappa=kappa, mu=params.mu)
    res = calibration.planar_sigma(sp, thick, params.relax_tcap, params.average_tcap,
                                   max_steps=params.max_steps or None)
    sigma = sp.sigma
    metrics = {"sigma_ratio": res["sigma"] / sigma, "sigma_pair_ratio": res["sigma_pair"] / sigma,
               "sigma_pressure_ratio": res["sigma_pressure"] / sigma, "P0_pa": res["p_bulk"],
               "P0_minus_calibration_pa": res["p_bulk"] - p0 if p0 is not None else float("nan"), "kappa": kappa}
    series = {"shape": "slab", "sigma_std": res["sigma_std"], "steps": res["steps"], "n": res["n"],
              "slab_dx": list(params.slab_dx), "sigma": sigma}
    return {"metrics": metrics, "series": series}


def _large_radii(p: Params) -> list:
    return [r for r in p.radii_dx if r >= p.large_from_dx] if p.dim == 2 else []


def reference(params: Params) -> dict:
    ref = {"sigma_ratio": 1.0}
    if params.shape == "slab":
        return ref
    if len(_large_radii(params)) >= 3:
        ref["sigma_ratio_large"] = 1.0
    ref.update({f"laplace_ratio_R{int(round(r))}": 1.0 for r in params.radii_dx})
    return ref


_B2 = "issue (engine core): σ within 3 % in 2D for R from 10 to 30 dx (the slope over the case's radii)"
_B2L = "the same 3 % on the drops with a flat bulk (R ≥ 21 dx = 3.5 r_c): the calibration checked on other radii"
_B3 = "issue (engine core): σ within 5 % in 3D for R from 6 to 12 dx"
_B3L = "the same 5 % on 3D drops ≥ 2.7 r_c (R = 16–24 dx), the calibration's regime, on radii other than its own"
_B2B = "Laplace's law holds for either sign of the curvature: the issue's 3 % for R from 10 to 30 dx, on bubbles"
_B2BL = "the same 3 % on the bubbles ≥ 21 dx (≥ 3.5 r_c)"
_BP = "the planar interface carries the calibrated σ (Kirkwood–Buff, no curvature): the 2D 3 %"
_BP3 = "the planar interface carries the calibrated σ (Kirkwood–Buff, no curvature): the issue's 3D 5 %"
_BC3 = "3D cylinders of radii other than the calibration's (its regime, ≥ 2.7 r_c): the issue's 3D 5 %"
_TOL_2D = {"2d/sigma_ratio": Tolerance("abs", 0.03, _B2), "2d/sigma_ratio_large": Tolerance("abs", 0.03, _B2L),
           "2d_bubble/sigma_ratio": Tolerance("abs", 0.03, _B2B),
           "2d_bubble/sigma_ratio_large": Tolerance("abs", 0.03, _B2BL),
           "2d_planar/sigma_ratio": Tolerance("abs", 0.03, _BP)}
TOLERANCES = {
    "smoke": {},
    "ci": {**_TOL_2D, "3d/sigma_ratio": Tolerance("abs", 0.05, _B3),
           "3d_planar/sigma_ratio": Tolerance("abs", 0.05, _BP3)},
    "paper": {**_TOL_2D, "3d/sigma_ratio": Tolerance("abs", 0.05, _B3),
              "3d_large/sigma_ratio": Tolerance("abs", 0.05, _B3L),
              "3d_planar/sigma_ratio": Tolerance("abs", 0.05, _BP3),
              "3d_cylinder/sigma_ratio": Tolerance("abs", 0.05, _BC3),
              "3d_cylinder_bubble/sigma_ratio": Tolerance("abs", 0.05, _BC3)},
}


def figures(result: dict, outdir: Path) -> list[Path]:
    import matplotlib

    from taichi_isph import calibration

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths: list[Path] = []
    series = {k: v for k, v in (result.get("series") or {}).items() if v and v.get("p_centre_pa")}
    if not series:
        return paths
    fig, axes = plt.subplots(1, len(series), figsize=(4.6 * len(series), 3.6), squeeze=False)
    for ax, (label, s) in zip(axes[0], sorted(series.items()), strict=True):
        R = np.asarray(s["radius_dx"], float)
        p = np.asarray(s["p_centre_pa"], float)
        curv = calibration.curvature_sign(s.get("shape", "drop")) * s["c"] / (R * _DX)  # signed c/R [1/m]
        p0 = s.get("P0_calibration_pa")
        ref0 = p0 if p0 is not None and math.isfinite(p0) else float(np.polyfit(curv, p, 1)[1])
        xs = np.linspace(min(0.0, curv.min() * 1.05), max(0.0, curv.max() * 1.05), 50)
        ax.plot(1e-3 * xs, s["sigma"] * xs, "k--", lw=0.8, label="Laplace: σ c/R")
        ax.plot(1e-3 * curv, p - ref0, "o", color="C0", label="ours: p_c − P0 (calibration)")
        for Ri, ci, pi in zip(R, curv, p - ref0, strict=True):
            ax.annotate(f"{Ri:g}", (1e-3 * ci, pi), fontsize=6, xytext=(3, -8), textcoords="offset points")
        ax.set_xlabel("curvature c/R [1/mm] (labels: R/dx)")
        ax.set_ylabel("Δp [Pa]")
        ax.set_title(f"{label}: pressure against signed curvature", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    cm.save_figure(fig, Path(outdir) / "laplace_slope.png", paths)
    return paths
