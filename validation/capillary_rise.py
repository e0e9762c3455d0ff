"""Capillary rise between two vertical plates in 2D (Nair & Pöschel 2017, §3.2, Table 1, Fig. 3).

Two parallel plates with a gap w between them dip into a liquid reservoir that is periodic along the
horizontal axis, under gravity. The liquid wets the plates (contact angle θ < 90°) and rises in the
gap. The vertical force balance on the liquid in the gap is exact for the *mean* height of that
liquid above the far, flat reservoir level (physics.md §8): two contact lines pull 2σ cosθ per unit
depth, the raised liquid weighs ρ g w h̄, so h̄ = 2σ cosθ / (ρ g w). The meniscus bottom lies lower
by ≈ B(θ) w, B(θ) = (1−sinθ)/(2cosθ) − (π/2 − θ − sinθ cosθ)/(4cos²θ) (the area between a circular
meniscus and its bottom tangent). Both heights are measured in the run relative to the reservoir
level measured in the same run in the middle of the outer region, far from the plates (the
reservoir level falls as liquid rises: the domain is finite).

The paper's "analytical" column (5.01/2.78/1.56 mm at w = 0.50/0.75/1.00 mm) is not ∝ 1/w
(h·w = 2.505, 2.085, 1.56 mm²), so its inputs are unknown (physics.md §8): we compare with the
exact formula for our own stated inputs and show the paper's table beside ours.

Reference: P. Nair, T. Pöschel, "Dynamic capillary phenomena using Incompressible SPH", Powders
and Grains 2017, EPJ Web of Conferences 140, 09003 (2017), §3.2, Table 1, Fig. 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from validation import _common as cm
from validation.protocol import Tolerance, params_to_dict

NAME = "capillary_rise"
REFERENCE = (
    "P. Nair, T. Pöschel, Dynamic capillary phenomena using Incompressible SPH, Powders and Grains 2017, "
    "EPJ Web Conf. 140, 09003 (2017), §3.2, Table 1, Fig. 3"
)

# 3M Fluorinert FC-40 (perfluoro tri-n-butylamine mixture), product data at 25 °C
FC40 = {"rho": 1855.0, "sigma": 0.016, "mu": 4.1e-3}  # kg/m³, N/m, Pa s (ν = 2.2 cSt)

ASSUMPTIONS = [
    "Liquid: 3M Fluorinert FC-40 (ρ = 1855 kg/m³, σ = 0.016 N/m, μ = 4.1 mPa s, ν = 2.2 cSt; 3M data "
    "at 25 °C); the paper does not name its liquid. Chosen for its small σ/ρ (8.6e-6 m³/s², capillary "
    "length 0.94 mm), which keeps the rise at 61/27/15 particles at w = 0.50/0.75/1.00 mm and gap/dx = "
    "10, and for its viscosity, which damps the rise close to critically at w = 0.5 mm (12ν/w² ≈ "
    "2√(g/L), L the liquid column in the gap) so that it settles in affordable time. Viscosity does not "
    "enter the equilibrium height.",
    "Contact angle θ = 30° on both plates and on the floor (a model wall property, like the paper's; "
    "not a measured FC-40 value): ≤ 45° so that a 1° error in θ moves h̄ by only tan θ · 1° = 1.0 %.",
    "Adhesion: the engine default wetting='calibrated', β from the θ(β) map measured on plate bridges 30 dx "
    "apart (tools/calibrate_wetting.py): the wall's single-wall angle, which theta_outer_meniscus checks. "
    "The gap at ci (10 dx) is narrower than 2 r_c = 12 dx, so liquid in it feels both plates. The plates "
    "are fixed walls, whose pressure carries the adhesion's share β_w of the liquid's (taichi_isph/pressure.py; "
    "until 2026-12-18 the extrapolated pairwise acceleration instead, which made the gap rise 1.2× what the "
    "outer menisci imply: docs/measurements.md).",
    "Resolution: dx = w / gap_dx with gap_dx = 10 at ci, 20 at paper (the same particle count across "
    "every gap); smoke: gap_dx = 6 and a few steps (checks only that it runs).",
    "Plates: thickness = wall_layers(params) layers (≥ r_c and ≥ 2h, physics.md §3), bottom edge "
    "plate_bottom_dx above the floor, top at least 1.25 h̄ + r_c above the initial level.",
    "Reservoir: periodic along x; the outer region between the outer faces of neighbouring plates is "
    "outer_lc capillary lengths wide, so that the outer menisci leave the measuring band in its "
    "middle (a quarter of the outer region) raised by ≤ ~2 % of h̄ (reported as reservoir_bias_est, "
    "from the exact single-wall meniscus profile superposed for both faces); initial depth depth_dx "
    "particles, with a floor wall of wall_layers layers. The liquid starts flat at the reservoir level "
    "in the gap too (no initial rise, nothing placed near the answer).",
    "Single-wall angle: theta_outer_meniscus fits the exact meniscus profile of one vertical wall to the "
    "liquid surface over the 30 columns next to each plate's outer face (final state), so that the run "
    "measures the wall's macroscopic angle beside the mean rise (a force balance in a gap of gap_dx "
    "particles, which is narrower than 2 r_c at ci).",
    "Heights: h_mean = liquid_height_mean over the gap (particle count × dx² / w) minus the same over "
    "the reservoir band; h_bottom = interface_height of the two central gap columns minus the "
    "reservoir level. Each is the mean over the last average_fraction (25 %) of the run.",
    "Equilibrium: a fixed run time per width, 0.12/0.16/0.28 s at w = 0.50/0.75/1.00 mm (ci), from "
    "the settling time of the linearised rise (near-critically damped at 0.5 mm, where a prototype "
    "was flat to 0.1 % from 0.09 s on; underdamped at the wider gaps, amplitude decay ≥ 6ν/w²) and "
    "the CPU budget, never from the result; the flatness is reported as rise_drift = (mean of the "
    "last 12.5 % − mean of the 12.5 % before) / h̄, and rise_std over the last 25 %. A drift above "
    "~1 % means the run had not settled. At the paper tier the 0.50 and 0.75 mm runs had not in 1.25× "
    "the ci time (drift +3.3 / +1.6 % on 2026-12-18): the contact lines move more slowly at the finer "
    "spacing, which the linearised rise does not contain (docs/measurements.md). So the paper tier runs "
    "on past that time, in quarters of it, until |rise_drift| <= settle_drift = 0.5 % or 5× the ci time "
    "(t_max); a flatness criterion, not the result's error.",
    "Time step: the engine's limits at dt_safety = 1 (the capillary limit binds). Larger steps "
    "(2×, 4×) were tried in a prototype and raised the spurious velocity 40–100×, which shook the "
    "contact lines loose; rejected. Smaller ones were measured at w = 1.00 mm (2026-12-18): h̄ is "
    "+1.6 % higher at dt_safety 0.5 and +1.8 % at 0.25, so the default step's Δt error is ≈ 1.7 % of h̄. "
    "It is kept for the CPU budget (docs/measurements.md, 'Why the rise still over-rises').",
    "Profiles: the default smooth well at ci (3 runs, to fit the CPU budget); the paper's cosine "
    "profile beside it at the paper tier (6 runs).",
]


@dataclass(frozen=True)
class Params:
    width: float = 0.5e-3  # gap between the plates w [m]
    gap_dx: int = 20  # w / dx: particles across the gap
    profile: str = "smooth"  # pairwise-force profile: "smooth" (engine default) or "cosine" (paper eq. 3)
    rho: float = FC40["rho"]  # liquid density [kg/m³]
    sigma: float = FC40["sigma"]  # surface tension [N/m]
    mu: float = FC40["mu"]  # dynamic viscosity [Pa s]
    theta0: float = 30.0  # static contact angle on the plates and the floor [deg]
    g: float = 9.81  # gravitational acceleration [m/s²]
    reservoir_bias_max: float = 0.01  # outer region made wide enough that the outer menisci raise the
    #                                   reservoir measuring band by at most this fraction of h̄
    depth_dx: int = 14  # initial liquid depth above the floor, in dx
    plate_bottom_dx: int = 6  # plate bottom edge above the floor, in dx
    plate_layers: int = 0  # plate thickness in particle layers (0: wall_layers(params))
    t_end: float = 0.1  # simulated time [s]; with t_max, the shortest run
    t_max: float = 0.0  # > t_end: go on past t_end in chunks of t_end/4 until |rise_drift| <= settle_drift or
    #                     t_max [s] (0: stop at t_end)
    settle_drift: float = 0.005  # the flatness that ends a run with t_max (a fraction of the analytical h̄)
    max_steps: int = 0  # stop after this many steps (0: no limit; smoke only)
    checkpoint_samples: int = 20  # a checkpoint in the run's folder every this many samples (0: none): a killed run
    #                               resumes (taichi_isph/resume.py)
    samples: int = 200  # h(t) samples over the run
    average_fraction: float = 0.25  # heights averaged over this last fraction of the run
    dt_safety: float = 1.0  # multiplies every engine time-step limit
    wetting: str = "calibrated"  # s_sl from the engine's measured θ(β) map (eq. 6 where none), or "young"
    wall_pressure: str = "solved"  # the engine's wall pressure: "solved" (default) or "local" (SimParams.wall_pressure)
    wall_slip: str = "no_slip"  # the walls' viscous condition: "no_slip" (default) or "free" (SimParams.wall_slip)
    adhesion_ratio: float | None = None  # β = s_sl/s_ll set directly instead of from θ0 (None: from θ0 and wetting)

    def __post_init__(self):
        checks = [
            ("wall_pressure", self.wall_pressure in ("solved", "local"), "'solved' or 'local'"),
            ("wall_slip", self.wall_slip in ("no_slip", "free"), "'no_slip' or 'free'"),
            ("adhesion_ratio", self.adhesion_ratio is None or 0.0 <= self.adhesion_ratio <= 1.5,
             "None or 0 <= adhesion_ratio <= 1.5"),
            ("wetting", self.wetting in ("calibrated", "young"), "'calibrated' or 'young'"),
            ("width", self.width > 0, "width > 0 m"),
            ("gap_dx", isinstance(self.gap_dx, int) and self.gap_dx >= 4, "an integer >= 4"),
            ("profile", self.profile in ("smooth", "cosine"), "'smooth' or 'cosine'"),
            ("theta0", 0.0 < self.theta0 < 90.0, "0 < theta0 < 90 (a wetting liquid rises)"),
            ("reservoir_bias_max", 0 < self.reservoir_bias_max < 1, "0 < reservoir_bias_max < 1"),
            ("depth_dx", self.depth_dx > self.plate_bottom_dx, "depth_dx > plate_bottom_dx"),
            ("plate_bottom_dx", self.plate_bottom_dx >= 1, "plate_bottom_dx >= 1"),
            ("t_end", self.t_end > 0, "t_end > 0 s"),
            ("t_max", self.t_max == 0 or self.t_max >= self.t_end, "0 (off) or t_max >= t_end"),
            ("settle_drift", 0 < self.settle_drift < 1, "0 < settle_drift < 1"),
            ("samples", self.samples >= 4, "samples >= 4"),
            ("checkpoint_samples", self.checkpoint_samples >= 0, "checkpoint_samples >= 0 (0: none)"),
            ("average_fraction", 0 < self.average_fraction <= 1, "0 < average_fraction <= 1"),
            ("rho", self.rho > 0, "rho > 0"),
            ("sigma", self.sigma > 0, "sigma > 0"),
            ("mu", self.mu > 0, "mu > 0"),
            ("g", self.g > 0, "g > 0"),
        ]
        cm.check_params(self, checks)


# Fixed run times per width [s], from the settling time of the linearised rise
# L x'' + (12ν/w²) L x' + g x = 0 (L ≈ h̄ + immersion + reservoir added mass ≈ 3–4 mm): near-critical
# at w = 0.5 mm (settled by ≈ 0.09 s in a prototype), underdamped at 0.75 and 1.0 mm where the
# amplitude decays at ≥ 6ν/w² = 23 and 13 /s (a prototype at 1.0 mm decayed at ≈ 24 /s).
_WIDTHS = (0.50e-3, 0.75e-3, 1.00e-3)
_CI_T_END = {0.50e-3: 0.12, 0.75e-3: 0.16, 1.00e-3: 0.28}


def _label(w: float, profile: str = "smooth") -> str:
    return f"w={1e3 * w:.2f}mm" + ("" if profile == "smooth" else f",{profile}")


TIERS = {
    "smoke": {"gap_dx": 6, "width": 1.0e-3, "t_end": 1.0e-3, "max_steps": 30, "samples": 5,
              "reservoir_bias_max": 0.2, "depth_dx": 10, "plate_bottom_dx": 4},
    "ci": {"gap_dx": 10},
    "paper": {"gap_dx": 20},
}

VARIANTS = {
    "smoke": [{"label": "smooth", "profile": "smooth"}, {"label": "cosine", "profile": "cosine"}],
    "ci": [{"label": _label(w), "width": w, "t_end": _CI_T_END[w]} for w in _WIDTHS],
    "paper": [
        {"label": _label(w, prof), "width": w, "profile": prof, "t_end": 1.25 * _CI_T_END[w],
         "t_max": 5.0 * _CI_T_END[w]}
        for prof in ("smooth", "cosine")
        for w in _WIDTHS
    ],
}


# -- analytical references (physics.md §8) ---------------------------------------------------------


def capillary_length(p: Params) -> float:
    return math.sqrt(p.sigma / (p.rho * p.g))


def mean_rise(p: Params) -> float:
    """h̄ = 2σ cosθ / (ρ g w) [m]: exact for the mean height in the gap above the far level."""
    return 2.0 * p.sigma * math.cos(math.radians(p.theta0)) / (p.rho * p.g * p.width)


def b_coefficient(theta_deg: float) -> float:
    """B(θ) = (1−sinθ)/(2cosθ) − (π/2 − θ − sinθ cosθ)/(4cos²θ): meniscus bottom = h̄ − B w."""
    t = math.radians(theta_deg)
    s, c = math.sin(t), math.cos(t)
    return (1.0 - s) / (2.0 * c) - (0.5 * math.pi - t - s * c) / (4.0 * c * c)


def wall_meniscus(d: np.ndarray, lc: float, theta_deg: float) -> np.ndarray:
    """Height of the exact 2D meniscus at distance d from one vertical wall (de Gennes, Brochard-Wyart,
    Quéré, *Capillarity and Wetting Phenomena*, §1.2): d/lc = arccosh(2lc/z) − √(4 − z²/lc²) − (same
    at z0), z0 = lc √(2(1 − sinθ)) the rise at the wall."""
    from scipy.optimize import brentq

    z0 = lc * math.sqrt(2.0 * (1.0 - math.sin(math.radians(theta_deg))))

    def xi(z):
        return math.acosh(2.0 * lc / z) - math.sqrt(4.0 - (z / lc) ** 2)

    x0 = xi(z0)
    out = []
    for di in np.atleast_1d(d):
        target = di / lc + x0
        lo = 1e-12 * lc
        if xi(lo) <= target:
            out.append(0.0)
        elif di <= 0:
            out.append(z0)
        else:
            out.append(brentq(lambda z, t=target: xi(z) - t, lo, z0))
    return np.asarray(out)


# -- set-up ----------------------------------------------------------------------------------------


def _sim_params(p: Params, domain_lo=(0.0, 0.0), domain_hi=(1.0, 1.0)):
    from taichi_isph.params import SimParams

    return SimParams(
        dim=2, dx=p.width / p.gap_dx, rho0=p.rho, mu=p.mu, sigma=p.sigma, theta_deg=p.theta0,
        gravity=(0.0, -p.g), profile=p.profile, dt_safety=p.dt_safety, wetting=p.wetting,
        wall_pressure=p.wall_pressure, wall_slip=p.wall_slip, adhesion_ratio=p.adhesion_ratio,
        domain_lo=tuple(domain_lo), domain_hi=tuple(domain_hi), periodic=(True, False),
    )


def layout(p: Params) -> dict:
    """Geometry in particle units (no Taichi): columns of the outer region / plates / gap, heights."""
    from taichi_isph.scenarios import wall_layers

    dx = p.width / p.gap_dx
    probe = _sim_params(p)
    layers = wall_layers(probe)
    plate = p.plate_layers or layers
    lc = capillary_length(p)
    n_out = 2 * max(int(math.ceil(lc / dx)), int(math.ceil(probe.rc / dx)))
    while True:  # the narrowest outer region whose measuring band is biased by <= reservoir_bias_max
        band = _band(n_out)
        if _bias(p, dx, n_out, band) <= p.reservoir_bias_max or n_out > 400 * lc / dx:
            break
        n_out += 2
    n_cols = n_out + 2 * plate + p.gap_dx
    h_dx = mean_rise(p) / dx
    top = p.depth_dx + int(math.ceil(1.15 * h_dx + probe.rc / dx)) + 4
    return {
        "dx": dx, "layers": layers, "plate": plate, "n_out": n_out, "n_cols": n_cols, "top": top,
        "band": band, "length": n_cols * dx, "x_gap_lo": (0.5 * n_out + plate) * dx,
        "x_gap_hi": (0.5 * n_out + plate + p.gap_dx) * dx, "rc": probe.rc, "h": probe.h,
    }


def _band(n_out: int) -> int:
    """Columns of the reservoir measuring band: the middle quarter of the outer region (even, >= 2)."""
    return max(2, 2 * int(round(0.125 * n_out)))


def build(p: Params):
    """The Simulation: floor, two plates in the middle of a periodic reservoir. Returns (sim, layout).

    x is periodic on [0, L); the outer region is split across x = 0 (its middle), plates and gap are
    in the middle of the box. The liquid fills y ∈ [0, depth) outside the plates, the gap included.
    """
    from taichi_isph import geometry
    from taichi_isph.particles import LIQUID, WALL
    from taichi_isph.simulation import Simulation

    lay = layout(p)
    dx, L = lay["dx"], lay["length"]
    plate_lo_l = lay["x_gap_lo"] - lay["plate"] * dx
    plate_hi_r = lay["x_gap_hi"] + lay["plate"] * dx
    y_plate, y_top = p.plate_bottom_dx * dx, lay["top"] * dx
    floor = geometry.lattice_box((0.0, -lay["layers"] * dx), (L, 0.0), dx)
    left = geometry.lattice_box((plate_lo_l, y_plate), (lay["x_gap_lo"], y_top), dx)
    right = geometry.lattice_box((lay["x_gap_hi"], y_plate), (plate_hi_r, y_top), dx)
    liquid = geometry.lattice_box((0.0, 0.0), (L, p.depth_dx * dx), dx)
    xs, ys = liquid[:, 0], liquid[:, 1]
    in_plate = (ys > y_plate) & (
        ((xs > plate_lo_l) & (xs < lay["x_gap_lo"])) | ((xs > lay["x_gap_hi"]) & (xs < plate_hi_r))
    )
    liquid = liquid[~in_plate]
    walls = np.vstack([floor, left, right])
    x = np.vstack([liquid, walls])
    kind = np.r_[np.full(len(liquid), LIQUID), np.full(len(walls), WALL)].astype(np.int32)
    params = _sim_params(p, (0.0, -(lay["layers"] + 1) * dx), (L, (lay["top"] + 2) * dx))
    lay["plates"] = [(plate_lo_l, lay["x_gap_lo"], y_plate, y_top), (lay["x_gap_hi"], plate_hi_r, y_plate, y_top)]
    return Simulation(params, x, kind), lay


def _bias(p: Params, dx: float, n_out: int, band: int) -> float:
    lc = capillary_length(p)
    k = np.arange(band) - 0.5 * band + 0.5  # band column centres, in dx from the outer region's middle
    d1 = (0.5 * n_out + k) * dx  # distances to the two outer plate faces
    d2 = (0.5 * n_out - k) * dx
    z = wall_meniscus(d1, lc, p.theta0) + wall_meniscus(d2, lc, p.theta0)
    return float(z.mean() / mean_rise(p))


def reservoir_bias(p: Params, lay: dict) -> float:
    """Estimated rise of the reservoir measuring band by the two outer menisci (the exact single-wall
    profile of each outer plate face, superposed), as a fraction of h̄."""
    return _bias(p, lay["dx"], lay["n_out"], lay["band"])


# -- measurement -----------------------------------------------------------------------------------


def measure(x: np.ndarray, lay: dict) -> dict:
    """Gap mean height, meniscus bottom and reservoir level [m] above the floor (y = 0)."""
    from taichi_isph import observers as o

    dx, L = lay["dx"], lay["length"]
    xu = cm.unwrap_periodic(x, (0.0, None), (L, None))  # the outer region's middle at x = 0
    half = 0.5 * lay["band"] * dx
    level = o.liquid_height_mean(xu, -half, half, dx, 0.0)
    gap = o.liquid_height_mean(x, lay["x_gap_lo"], lay["x_gap_hi"], dx, 0.0)
    mid = 0.5 * (lay["x_gap_lo"] + lay["x_gap_hi"])
    try:
        bottom = o.interface_height(x, (mid - dx, mid + dx), dx=dx)
    except ValueError:  # no liquid in the central columns
        bottom = float("nan")
    return {"level": level, "gap": gap, "bottom": bottom}


def outer_meniscus_angle(x: np.ndarray, lay: dict, p: Params, level: float, columns: int = 30) -> float:
    """θ of the single-wall menisci on the plates' outer faces: the contact angle whose exact meniscus profile
    (:func:`wall_meniscus`) fits the liquid column tops z(d) over the first ``columns`` columns next to each
    face, at most half the outer region (least squares, both faces averaged). A macroscopic angle on one
    wall, measured in the same run as the rise."""
    from scipy.optimize import minimize_scalar

    from taichi_isph import observers as o

    dx, lc = lay["dx"], capillary_length(p)
    columns = min(columns, lay["n_out"] // 2)  # up to the middle of the outer region
    faces = ((lay["x_gap_lo"] - lay["plate"] * dx, -1.0), (lay["x_gap_hi"] + lay["plate"] * dx, 1.0))
    angles = []
    for face, side in faces:
        d, z = [], []
        for k in range(columns):
            a, b = sorted((face + side * k * dx, face + side * (k + 1) * dx))
            try:
                z.append(o.interface_height(x, (a, b), dx=dx) - level)
            except ValueError:  # an empty column
                continue
            d.append((k + 0.5) * dx)
        d, z = np.asarray(d), np.asarray(z)
        if d.size < 3:
            return float("nan")
        res = minimize_scalar(lambda th, d=d, z=z: float(np.sum((wall_meniscus(d, lc, th) - z) ** 2)),
                              bounds=(1.0, 89.0), method="bounded")
        angles.append(res.x)
    return float(np.mean(angles))


def simulate(params: Params, outdir: Path, arch_info) -> dict:
    from taichi_isph.resume import WorkFolder

    def start():
        sim, lay = build(params)
        return sim, {"lay": lay, "level0": measure(sim.liquid_positions(), lay)["level"]}

    # the run's identity: every parameter but how often it checkpoints
    run = {k: v for k, v in params_to_dict(params).items() if k != "checkpoint_samples"}
    work = WorkFolder(outdir, run, params.checkpoint_samples, replace_other=True)
    sim = work.start(start)
    lay, level0 = work.extra["lay"], work.extra["level0"]
    dx = lay["dx"]
    h_ref = mean_rise(params)

    def sample(s):
        m = measure(s.liquid_positions(), lay)
        return {"t": s.t, "h_mean": m["gap"] - m["level"], "h_bottom": m["bottom"] - m["level"],
                "level": m["level"], "umax": s.timestep.vmax}

    observer = work.observer(params.t_end / params.samples, sample)
    series = work.series
    sim.run(params.t_end, [observer], max_steps=(params.max_steps - sim.steps) if params.max_steps else None,
            progress=False)
    # with t_max (the paper tier): on until the rise is flat, judged by the same drift that is reported
    while sim.t < params.t_max and not abs(cm.window_drift(series["h_mean"], params.average_fraction)) <= (
            params.settle_drift * h_ref):
        sim.run(min(sim.t + 0.25 * params.t_end, params.t_max), [observer], max_steps=params.max_steps or None,
                progress=False)
    x_final = sim.liquid_positions()
    frac = params.average_fraction
    h_mean = cm.window_mean(series["h_mean"], frac)
    h_bottom = cm.window_mean(series["h_bottom"], frac)
    umax = sim.timestep.vmax
    cos_app = h_mean * params.rho * params.g * params.width / (2.0 * params.sigma)
    level_end = cm.window_mean(series["level"], frac)
    metrics = {
        "h_mean_mm": 1e3 * h_mean,
        "h_bottom_mm": 1e3 * h_bottom,
        "h_analytic_mm": 1e3 * h_ref,
        "error_pct": 100.0 * (h_mean - h_ref) / h_ref,
        "theta_apparent": math.degrees(math.acos(min(1.0, max(-1.0, cos_app)))),
        "theta_outer_meniscus": outer_meniscus_angle(x_final, lay, params, level_end),
        "rise_drift": cm.window_drift(series["h_mean"], frac) / h_ref,
        "rise_std": cm.window_std(series["h_mean"], frac) / h_ref,
        "reservoir_drop_mm": 1e3 * (level0 - cm.window_mean(series["level"], frac)),
        "reservoir_bias_est": reservoir_bias(params, lay),
        "ca_spurious": params.mu * umax / params.sigma,
        "h_mean_dx": h_mean / dx,
        "adhesion_ratio": sim.strengths.s_sl / sim.strengths.s_ll,
        "wetting_calibrated": float(bool(getattr(sim.strengths, "wetting_calibrated", False))),
        "steps": sim.steps,
        "n_particles": sim.n,
        "t_end_s": sim.t,
    }
    cm.save_npz(Path(outdir) / "final.npz", x=sim.state()["x"], kind=sim.state()["kind"])
    work.finish()
    xc = 0.5 * (lay["x_gap_lo"] + lay["x_gap_hi"])
    level = cm.window_mean(series["level"], frac)
    out = {
        "t": cm.rounded(series["t"], 6),
        "h_mean_mm": cm.rounded(1e3 * np.asarray(series["h_mean"]), 5),
        "h_bottom_mm": cm.rounded(1e3 * np.asarray(series["h_bottom"]), 5),
        "level_mm": cm.rounded(1e3 * np.asarray(series["level"]), 5),
        "umax": cm.rounded(series["umax"], 4),
        "x_mm": cm.rounded(1e3 * (x_final[:, 0] - xc), 5),
        "y_mm": cm.rounded(1e3 * (x_final[:, 1] - level), 5),
        "plates_mm": [[1e3 * (a - xc), 1e3 * (b - xc), 1e3 * (c - level), 1e3 * (d - level)]
                      for a, b, c, d in lay["plates"]],
        "dx_mm": 1e3 * dx,
        "h_analytic_mm": 1e3 * h_ref,
    }
    return {"metrics": metrics, "series": out, "diagnostics": sim.diagnostics(), "resume": work.summary()}


def reference(params: Params) -> dict:
    h = mean_rise(params)
    return {
        "h_mean_mm": 1e3 * h,
        "h_bottom_mm": 1e3 * (h - b_coefficient(params.theta0) * params.width),
        "theta_apparent": params.theta0,
        "theta_outer_meniscus": params.theta0,
    }


_BASIS_CI = "issue: ≤ 5 % at ci (gap/dx = 10; the paper's own errors are +2.2, +6.1, −16 %)"
_BASIS_PAPER = "issue: ≤ 3 % at paper (gap/dx = 20)"
_BASIS_WALL = ("θ0 on one wall, read from the exact single-wall meniscus (de Gennes et al. §1.2) on the plates' "
               "outer faces; ±5° as for the sessile drops (contact-angle case)")
TOLERANCES = {
    "ci": {"h_mean_mm": Tolerance("rel", 0.05, _BASIS_CI), "theta_outer_meniscus": Tolerance("abs", 5.0, _BASIS_WALL)},
    "paper": {"h_mean_mm": Tolerance("rel", 0.03, _BASIS_PAPER),
              "theta_outer_meniscus": Tolerance("abs", 5.0, _BASIS_WALL)},
}

# the paper's Table 1: width [mm] → (analytical, SPH) [mm]
PAPER_TABLE = {0.50e-3: (5.01, 5.12), 0.75e-3: (2.78, 2.95), 1.00e-3: (1.56, 1.31)}
PAPER = {}
for _w, (_ana, _sph) in PAPER_TABLE.items():
    for _prof in ("smooth", "cosine"):
        _lab = _label(_w, _prof)
        PAPER[f"{_lab}/h_mean_mm"] = _sph
        PAPER[f"{_lab}/h_analytic_mm"] = _ana
        PAPER[f"{_lab}/error_pct"] = round(100.0 * (_sph - _ana) / _ana, 2)


def figures(result: dict, outdir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    outdir = Path(outdir)
    series = {k: v for k, v in (result.get("series") or {}).items() if v and v.get("x_mm")}
    paths = []
    if not series:
        return paths
    labels = list(series)
    fig, axes = plt.subplots(1, len(labels), figsize=(3.0 * len(labels), 4.2), squeeze=False)
    for ax, lab in zip(axes[0], labels, strict=True):
        s = series[lab]
        x, y = np.asarray(s["x_mm"], float), np.asarray(s["y_mm"], float)
        pl = s["plates_mm"]
        span = max(abs(pl[0][0]), abs(pl[1][1])) * 3.0
        keep = np.abs(x) < span
        ax.scatter(x[keep], y[keep], s=2.0, c="tab:blue", lw=0)
        for a, b, c, d in pl:
            ax.add_patch(Rectangle((a, c), b - a, d - c, color="0.5", zorder=0))
        h = s["h_analytic_mm"]
        ax.axhline(0.0, color="k", lw=0.6, ls=":")
        ax.plot([pl[0][1], pl[1][0]], [h, h], "r--", lw=1.0, label="h̄ analytic")
        ax.set_xlim(-span, span)
        ax.set_aspect("equal")
        ax.set_title(lab, fontsize=9)
        ax.set_xlabel("x [mm]")
    axes[0][0].set_ylabel("height above reservoir level [mm]")
    axes[0][0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    cm.save_figure(fig, outdir / "capillary_rise_columns.png", paths)

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for i, lab in enumerate(labels):
        s = series[lab]
        t = np.asarray(s["t"], float)
        h = np.asarray([np.nan if v is None else v for v in s["h_mean_mm"]], float)
        color = f"C{i}"
        ax.plot(1e3 * t, h, color=color, label=f"{lab} (SPH)")
        ax.axhline(s["h_analytic_mm"], color=color, ls="--", lw=0.8)
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("mean rise h̄ [mm]")
    ax.set_title("mean height in the gap above the reservoir level (dashed: 2σcosθ/ρgw)", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    cm.save_figure(fig, outdir / "capillary_rise_h_t.png", paths)
    return paths
