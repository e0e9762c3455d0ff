"""Static contact angle of a sessile drop (Nair & Pöschel 2017, §3.1, Figs. 1–2).

A drop of fixed volume on a flat, periodic substrate, with no gravity, relaxes to the spherical cap
(3D) or circular segment (2D) whose contact angle θ0 is set through the pairwise solid–liquid strength
s_sl: by the engine's measured θ(β) map (default), or by Young's law cos θ0 = (2 s_sl − s_ll)/s_ll
(paper eq. 6). For a cap of sphere radius R:
V = (πR³/3)(1−cosθ)²(2+cosθ) (3D), A = R²(θ − sinθ cosθ) (2D), base half-width a = R sinθ,
height H = R(1−cosθ), tan(θ/2) = H/a (physics.md §8). θ is measured three ways on the relaxed drop:
the paper's linear regression of the six free-surface particles nearest the substrate on each
side; a circle (2D) / sphere (3D) fitted to the free surface above 2 dx; and the cap geometry
tan(θ/2) = H/a. The same three measurements on an *ideal*, lattice-filled cap of the same volume
and resolution give each method's own bias (physics.md §10); the tolerance is judged on the fit and
cap angles, whose ideal-shape bias is small, and the paper's regression is reported beside them.
θ(t) is recorded for every run.

Reference: P. Nair, T. Pöschel, "Dynamic capillary phenomena using Incompressible SPH", Powders
and Grains 2017, EPJ Web of Conferences 140, 09003 (2017), §3.1, Fig. 1 (relaxed profiles for
θ0 = 30–150°), Fig. 2 (θ(t) for two angles). The paper gives figures only, no numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from validation import _common as cm
from validation.protocol import Tolerance, params_to_dict

NAME = "contact_angle"
REFERENCE = (
    "P. Nair, T. Pöschel, Dynamic capillary phenomena using Incompressible SPH, Powders and Grains 2017, "
    "EPJ Web Conf. 140, 09003 (2017), §3.1, Figs. 1-2"
)
ASSUMPTIONS = [
    "Liquid: water's density and surface tension (ρ = 1000 kg/m³, σ = 0.072 N/m), the paper's "
    "collision-case liquid, with μ = 0.02 Pa s (20× water; Ohnesorge number μ/√(ρσR0) = 0.17 at "
    "R0 = 200 μm). At μ = 1e-3 Pa s (Oh = 0.008) the drop oscillates for many capillary times; the "
    "equilibrium angle does not depend on μ, and 0.02 Pa s is also the viscosity at which the "
    "engine's σ calibration was measured (taichi_isph.calibration.drop_params).",
    "Initial shape: a half-disc (2D) / hemisphere (3D) of radius R0 for θ0 ≤ 90°, as in the paper; "
    "for θ0 > 90° a cap already at the target angle with the same volume, because a half-disc start "
    "launches hydrophobic drops off the wall (physics.md §11). For θ0 > 90° the case therefore "
    "checks that the target cap is an equilibrium that stays on the wall, not that it is reached "
    "from another shape. θ0 = 30° and 60° run from both sides: the half-disc (the line advances) and, as "
    "the variants ',start=target', the θ0 cap itself (the line recedes if the static angle is larger). "
    "Each is judged by the same tolerance; their difference (combined/<label>:start_dependence_fit, "
    "reported only) is 0 on an ideal wall, and a pinned contact line keeps whichever angle it starts at.",
    "Resolution: dx = 10 μm, R0 = 20 dx at ci (2D) and paper (3D); smoke: R0 = 8 dx and a few steps "
    "(checks only that it runs and stays finite). The substrate is periodic along the wall and "
    "wall_layers(params) thick (≥ r_c and ≥ 2h), as built by scenarios.sessile_drop.",
    "Run time: t_end_tcap = 8 capillary times t_cap = √(ρR0³/σ) at ci and paper. Measured "
    "2026-12-17 (2D, R0 = 20 dx, μ = 0.02 Pa s, smooth profile, one 12 t_cap run): the 30° drop, the "
    "slowest to settle (it spreads from the half-disc), reads 39.5 / 37.7 / 37.0° by the circle fit at "
    "4 / 8 / 12 t_cap (−0.2° per t_cap at the end); the 150° drop wobbles by ±2° about 155° from "
    "1 t_cap on. θ, base and height are averaged over the last 25 % of the run (samples every "
    "0.05 t_cap); theta_fit_drift = mean of the last 12.5 % − mean of the 12.5 % before measures "
    "whether it had settled.",
    "Measurement: substrate plane at y = 0 (the wall surface, half a spacing below the first liquid "
    "layer); the free surface is the position-divergence detector with the liquid's mirror image "
    "as the wall's support (taichi_isph.observers); the drop is unwrapped across the periodic "
    "boundary about the domain centre before measuring.",
    "Reference values for base half-width and height: the circular segment / spherical cap of "
    "angle θ0 with the drop's own volume, N dx^dim (N liquid particles).",
    "Time step: the engine's limits at dt_safety = 1 (the capillary limit binds, ~900 steps per "
    "t_cap at R0 = 20 dx).",
    "Adhesion: the engine default wetting='calibrated': β = s_sl/s_ll from the measured θ(β) map of the smooth "
    "profile (tools/calibrate_wetting.py, taichi_isph/calibration.json), measured on a liquid bridge "
    "between two plates 30 dx apart in 2D; no sessile drop enters it, so these drops verify it. Young's eq. 6 "
    "(the paper's relation) sets walls that read within 5° of their θ up to 70° and 15–37° too high on "
    "hydrophobic walls in this model (docs/measurements.md, the wall's share of the liquid pressure) and runs "
    "with `--set wetting=young`. The paper's cosine profile has no map (its contact line pins, "
    "tools/wetting_cosine_2d.json) and runs with Young's eq. 6. 3D runs use the smooth profile's 3D map, measured "
    "on 3D plate bridges 14 dx deep, periodic along the plates, 30 dx apart for β ≥ 0.86 and 20 dx apart below "
    "(since 2026-12-25; 20 dx throughout from 2026-12-24, and until then eq. 6, which reads 30 / 60 / 90° as "
    "18 / 54 / 104° on these hemispheres).",
    "Both pairwise profiles at ci and paper: the engine default 'smooth' (r_c = 6 dx, h = 2 dx) and "
    "the paper's 'cosine' (eq. 3; r_c = 4 dx, h = 1.5 dx), each with its own σ calibration; "
    "tolerances are judged on both.",
]

THETAS = (30.0, 60.0, 90.0, 120.0, 150.0)
PROFILES = ("smooth", "cosine")


@dataclass(frozen=True)
class Params:
    dim: int = 3  # 3: hemispherical drop (the paper); 2: half-disc
    theta0: float = 90.0  # target contact angle [deg]
    profile: str = "smooth"  # pairwise-force profile: "smooth" (engine default) or "cosine" (paper eq. 3)
    radius_dx: float = 20.0  # radius R0 of the initial half-disc / hemisphere, in dx
    dx: float = 1.0e-5  # particle spacing [m]
    rho: float = 1000.0  # liquid density [kg/m³]
    sigma: float = 0.072  # surface tension [N/m]
    mu: float = 0.02  # dynamic viscosity [Pa s]
    t_end_tcap: float = 8.0  # run time in capillary times √(ρR0³/σ)
    sample_tcap: float = 0.05  # θ(t) sampling interval in capillary times
    average_fraction: float = 0.25  # θ averaged over this last fraction of the run
    start: str = "auto"  # "auto": half-disc if θ0 ≤ 90 else target cap; "half"; "target"
    max_steps: int = 0  # stop after this many steps (0: no limit; smoke only)
    checkpoint_tcap: float = 0.5  # a checkpoint in the run's folder this often [t_cap] (0: none): a killed run resumes
    dt_safety: float = 1.0  # multiplies every engine time-step limit
    wetting: str = "calibrated"  # s_sl from the engine's measured θ(β) map (eq. 6 where none), or "young"
    wall_pressure: str = "solved"  # the engine's wall pressure: "solved" (default) or "local" (SimParams.wall_pressure)
    wall_slip: str = "no_slip"  # the walls' viscous condition: "no_slip" (default) or "free" (SimParams.wall_slip)
    adhesion_ratio: float | None = None  # β = s_sl/s_ll set directly instead of from θ0 (None: from θ0 and wetting)

    def __post_init__(self):
        checks = [
            ("dim", self.dim in (2, 3), "2 or 3"),
            ("wall_pressure", self.wall_pressure in ("solved", "local"), "'solved' or 'local'"),
            ("wall_slip", self.wall_slip in ("no_slip", "free"), "'no_slip' or 'free'"),
            ("adhesion_ratio", self.adhesion_ratio is None or 0.0 <= self.adhesion_ratio <= 1.5,
             "None or 0 <= adhesion_ratio <= 1.5"),
            ("wetting", self.wetting in ("calibrated", "young"), "'calibrated' or 'young'"),
            ("theta0", 0.0 < self.theta0 < 180.0, "0 < theta0 < 180"),
            ("profile", self.profile in PROFILES, f"one of {list(PROFILES)}"),
            ("radius_dx", self.radius_dx >= 4, "radius_dx >= 4"),
            ("dx", self.dx > 0, "dx > 0 m"),
            ("rho", self.rho > 0, "rho > 0"),
            ("sigma", self.sigma > 0, "sigma > 0"),
            ("mu", self.mu > 0, "mu > 0"),
            ("t_end_tcap", self.t_end_tcap > 0, "t_end_tcap > 0"),
            ("sample_tcap", self.sample_tcap > 0, "sample_tcap > 0"),
            ("average_fraction", 0 < self.average_fraction <= 1, "0 < average_fraction <= 1"),
            ("start", self.start in ("auto", "half", "target"), "'auto', 'half' or 'target'"),
            ("max_steps", self.max_steps >= 0, "max_steps >= 0"),
            ("checkpoint_tcap", self.checkpoint_tcap == 0 or self.checkpoint_tcap >= self.sample_tcap,
             "0 (none) or checkpoint_tcap >= sample_tcap"),
        ]
        cm.check_params(self, checks)


def _label(profile: str, theta: float) -> str:
    return f"{profile},theta0={theta:g}"


def _cap_label(profile: str, theta: float) -> str:
    """The label of the same drop started as the θ0 cap (OTHER_SIDE)."""
    return _label(profile, theta) + ",start=target"


TIERS = {
    "smoke": {"dim": 2, "radius_dx": 8.0, "t_end_tcap": 0.2, "sample_tcap": 0.02, "max_steps": 12},
    "ci": {"dim": 2, "radius_dx": 20.0, "t_end_tcap": 8.0},
    "paper": {"dim": 3, "radius_dx": 20.0, "t_end_tcap": 8.0},
}

_ALL = [{"label": _label(p, t), "profile": p, "theta0": t} for p in PROFILES for t in THETAS]
# The same wetting approached from the other side: for θ0 ≤ 90° the paper's half-disc start spreads (the contact
# line advances); these drops start as the θ0 cap itself, so that the pair brackets the static angle and
# combine() reports how far the two ends lie apart (0 on an ideal wall; a pinned line keeps each start's angle).
OTHER_SIDE = (30.0, 60.0)
_FROM_CAP = [{"label": _cap_label(p, t), "profile": p, "theta0": t, "start": "target"}
             for p in PROFILES for t in OTHER_SIDE]
VARIANTS = {
    "smoke": [
        {"label": _label("smooth", 60.0), "profile": "smooth", "theta0": 60.0},
        {"label": _label("cosine", 120.0), "profile": "cosine", "theta0": 120.0},
    ],
    "ci": _ALL + _FROM_CAP,
    "paper": _ALL + _FROM_CAP,
}


# -- geometry (no Taichi) --------------------------------------------------------------------------


def start_angle(p: Params) -> float:
    if p.start == "half" or (p.start == "auto" and p.theta0 <= 90.0):
        return 90.0
    return p.theta0


def initial_liquid_count(p: Params) -> int:
    """Particles of the initial drop, as ``scenarios.sessile_drop`` builds it (a cap of the volume of
    a hemisphere / half-disc of radius R0 at the start angle)."""
    from taichi_isph import geometry

    R0 = p.radius_dx * p.dx
    area = geometry.cap_area(R0, 90.0, p.dim)
    th = start_angle(p)
    R = geometry.cap_radius_for_area(area, th, p.dim)
    return len(geometry.cap(np.zeros(p.dim), R, th, p.dx, up_axis=1))


def equilibrium_radius(p: Params, n_liquid: int) -> float:
    """Sphere radius of the cap of angle θ0 holding the drop's volume N dx^dim."""
    from taichi_isph import geometry

    return geometry.cap_radius_for_area(n_liquid * p.dx**p.dim, p.theta0, p.dim)


def capillary_time(p: Params) -> float:
    return math.sqrt(p.rho * (p.radius_dx * p.dx) ** 3 / p.sigma)


# -- measurement -----------------------------------------------------------------------------------


def measure(x: np.ndarray, level: float, dx: float) -> dict:
    """θ by the three methods, base half-width, height and the lift-off gap of a drop on y = level."""
    from taichi_isph import observers as o

    try:
        fit = o.contact_angle_circle(x, level, dx)
    except ValueError:
        fit = float("nan")
    cap = o.contact_angle_cap(x, level, dx)
    try:
        left, right = o.contact_angle_regression(x, level, dx)
    except ValueError:
        left = right = float("nan")
    return {
        "fit": fit,
        "cap": cap["theta_deg"],
        "reg_left": left,
        "reg_right": right,
        "a": cap["base_half_width"],
        "H": cap["height"],
        "gap": float(x[:, 1].min() - level - 0.5 * dx),  # 0 when the first layer touches the wall
    }


def ideal_cap(p: Params, n_liquid: int) -> np.ndarray:
    """A lattice-filled cap of angle θ0 with the drop's volume, on the plane y = 0."""
    from taichi_isph import geometry

    return geometry.cap(np.zeros(p.dim), equilibrium_radius(p, n_liquid), p.theta0, p.dx, up_axis=1)


def _reg(m: dict) -> float:
    v = [a for a in (m["reg_left"], m["reg_right"]) if math.isfinite(a)]
    return float(np.mean(v)) if v else float("nan")


def _profile_slice(x: np.ndarray, level: float, dx: float) -> tuple[np.ndarray, np.ndarray]:
    """(positions of the plane through the centroid, free-surface mask) for the profile figure."""
    from taichi_isph import observers as o

    mirror = x.copy()
    mirror[:, 1] = 2.0 * level - mirror[:, 1]
    surf = o.free_surface(x, dx, support=mirror)
    if x.shape[1] == 3:
        d = x[:, 2] - x[:, 2].mean()
        keep = (d >= -0.5 * dx * (1 + 1e-9)) & (d < 0.5 * dx * (1 - 1e-9))
        return x[keep], surf[keep]
    return x, surf


def simulate(params: Params, outdir: Path, arch_info) -> dict:
    from taichi_isph import scenarios
    from taichi_isph.resume import WorkFolder

    p = params

    def build():
        # sessile_drop validates a probe SimParams before it sets the domain; in 3D the 2D defaults of
        # domain_lo/hi/periodic would fail there, so pass 3-tuples (sessile_drop replaces them)
        box = {} if p.dim == 2 else {"domain_lo": (0.0,) * 3, "domain_hi": (1.0,) * 3, "periodic": (False,) * 3}
        sim, level = scenarios.sessile_drop(
            p.theta0, p.radius_dx, start_angle(p), dx=p.dx, dim=p.dim, rho0=p.rho, sigma=p.sigma, mu=p.mu,
            profile=p.profile, dt_safety=p.dt_safety, wetting=p.wetting, wall_pressure=p.wall_pressure,
            wall_slip=p.wall_slip, adhesion_ratio=p.adhesion_ratio, **box,
        )
        return sim, {"level": level}

    # the run's identity: every parameter but how often it checkpoints
    run = {k: v for k, v in params_to_dict(p).items() if k != "checkpoint_tcap"}
    work = WorkFolder(outdir, run, round(p.checkpoint_tcap / p.sample_tcap), replace_other=True)
    sim = work.start(build)
    level = work.extra["level"]
    sp = sim.params
    centre = [0.5 * (sp.domain_lo[a] + sp.domain_hi[a]) if sp.periodic[a] else None for a in range(p.dim)]
    length = [sp.domain_hi[a] - sp.domain_lo[a] if sp.periodic[a] else None for a in range(p.dim)]
    tcap = capillary_time(p)
    keys = ("t", "fit", "cap", "reg_left", "reg_right", "a", "H", "gap", "umax")

    def liquid(sm):
        return cm.unwrap_periodic(sm.liquid_positions(), centre, length)

    def sample(sm):
        m = measure(liquid(sm), level, p.dx)
        return {"t": sm.t / tcap, "umax": sm.timestep.vmax, **{k: m[k] for k in keys[1:-1]}}

    sim.run(p.t_end_tcap * tcap, [work.observer(p.sample_tcap * tcap, sample)],
            max_steps=(p.max_steps - sim.steps) if p.max_steps else None, progress=False)
    s = work.series

    x = liquid(sim)
    n_liq = len(x)
    f = p.average_fraction
    reg = [_reg({"reg_left": a, "reg_right": b}) for a, b in zip(s["reg_left"], s["reg_right"], strict=True)]
    ideal = measure(ideal_cap(p, n_liq), 0.0, p.dx)
    bias_fit, bias_cap, bias_reg = ideal["fit"] - p.theta0, ideal["cap"] - p.theta0, _reg(ideal) - p.theta0
    theta_reg = cm.window_mean(reg, f)
    umax = sim.timestep.vmax
    metrics = {
        "theta_fit": cm.window_mean(s["fit"], f),
        "theta_cap": cm.window_mean(s["cap"], f),
        "theta_regression": theta_reg,
        "bias_fit": bias_fit,
        "bias_cap": bias_cap,
        "bias_regression": bias_reg,
        "theta_regression_debiased": theta_reg - bias_reg,
        "theta_fit_drift": cm.window_drift(s["fit"], f),
        "theta_fit_std": cm.window_std(s["fit"], f),
        "base_half_width_um": 1e6 * cm.window_mean(s["a"], f),
        "height_um": 1e6 * cm.window_mean(s["H"], f),
        "liftoff_gap_dx": s["gap"][-1] / p.dx if s["gap"] else float("nan"),
        "ca_spurious": p.mu * umax / p.sigma,
        "adhesion_ratio": sim.strengths.s_sl / sim.strengths.s_ll,
        "wetting_calibrated": float(bool(getattr(sim.strengths, "wetting_calibrated", False))),
        "n_liquid": n_liq,
        "steps": sim.steps,
        "t_end_tcap": sim.t / tcap,
    }
    prof_x, prof_surf = _profile_slice(x, level, p.dx)
    R0 = p.radius_dx * p.dx
    cx = x[:, 0].mean()
    st = sim.state()
    cm.save_npz(Path(outdir) / "final.npz", x=st["x"], kind=st["kind"], v=st["v"], p=st["p"])
    work.finish()
    series = {
        "t_tcap": cm.rounded(s["t"], 5),
        "theta_fit": cm.rounded(s["fit"], 5),
        "theta_cap": cm.rounded(s["cap"], 5),
        "theta_reg_left": cm.rounded(s["reg_left"], 5),
        "theta_reg_right": cm.rounded(s["reg_right"], 5),
        "umax": cm.rounded(s["umax"], 4),
        "profile_x": cm.rounded((prof_x[:, 0] - cx) / R0, 5),
        "profile_y": cm.rounded((prof_x[:, 1] - level) / R0, 5),
        "profile_surface": [bool(b) for b in prof_surf],
        "R_eq_over_R0": equilibrium_radius(p, n_liq) / R0,
        "dx_over_R0": p.dx / R0,
    }
    return {"metrics": metrics, "series": series, "diagnostics": sim.diagnostics(), "resume": work.summary(),
            "strengths": {k: getattr(sim.strengths, k) for k in
                          ("s_ll", "s_sl", "kappa", "calibrated", "wetting_calibrated") if hasattr(sim.strengths, k)}}


def reference(params: Params) -> dict:
    t = math.radians(params.theta0)
    R = equilibrium_radius(params, initial_liquid_count(params))
    return {
        "theta_fit": params.theta0,
        "theta_cap": params.theta0,
        "theta_regression": params.theta0,
        "theta_regression_debiased": params.theta0,
        "base_half_width_um": 1e6 * R * math.sin(t),
        "height_um": 1e6 * R * (1.0 - math.cos(t)),
    }


_CI = "issue: |θ − θ0| ≤ 5° at ci (2D, R0 = 20 dx); ideal-cap bias of this method ≤ ~2° (bias_* metrics)"
_PAPER_TOL = "issue: |θ − θ0| ≤ 3° at paper (3D, R0 = 20 dx)"
TOLERANCES = {
    "ci": {"theta_fit": Tolerance("abs", 5.0, _CI), "theta_cap": Tolerance("abs", 5.0, _CI)},
    "paper": {"theta_fit": Tolerance("abs", 3.0, _PAPER_TOL), "theta_cap": Tolerance("abs", 3.0, _PAPER_TOL)},
}


def combine(measured: dict) -> tuple[dict, dict]:
    """Start dependence of the relaxed angle, per profile and θ0 ≤ 90°: θ_fit from the half-disc minus θ_fit from
    the θ0 cap (reported, not judged: 0 on an ideal wall, where one static angle is reached from either side)."""
    out = {}
    for p in PROFILES:
        for t in OTHER_SIDE:
            spread, cap = measured.get(_label(p, t), {}), measured.get(_cap_label(p, t), {})
            if "theta_fit" in spread and "theta_fit" in cap:
                out[f"{_label(p, t)}:start_dependence_fit"] = spread["theta_fit"] - cap["theta_fit"]
    return out, {}


# The paper shows Figs. 1-2 only (profiles, θ(t)); it states no number to compare with.
PAPER: dict = {}


# -- figures ---------------------------------------------------------------------------------------


def _variants(result: dict) -> list[tuple[str, dict, dict]]:
    """(label, params, series) of the runs that produced series, in the results' order."""
    out = []
    for label, s in (result.get("series") or {}).items():
        prm = (result.get("params") or {}).get(label, {})
        if s and s.get("t_tcap") and prm:
            out.append((label, prm, s))
    return out


def _from_cap(prm: dict) -> bool:
    """A drop of θ0 ≤ 90° started as the θ0 cap (OTHER_SIDE) rather than as the paper's half-disc."""
    return prm.get("start") == "target" and prm.get("theta0", 180.0) <= 90.0


def _arr(v) -> np.ndarray:
    return np.asarray([np.nan if a is None else a for a in v], float)


def figures(result: dict, outdir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    every = _variants(result)
    runs = [r for r in every if not _from_cap(r[1])]  # the paper's starts (Fig. 1, the summary)
    from_cap = [r for r in every if _from_cap(r[1])]
    if not runs:
        return []
    profiles = [pr for pr in PROFILES if any(prm.get("profile") == pr for _, prm, _ in runs)]
    thetas = sorted({prm["theta0"] for _, prm, _ in runs})
    colors = {th: plt.cm.viridis(i / max(1, len(thetas) - 1)) for i, th in enumerate(thetas)}
    paths = []

    # Fig. 1: relaxed profiles (free-surface particles) with the ideal segment of the same volume
    fig, axes = plt.subplots(len(profiles), 1, figsize=(7.0, 1.9 * len(profiles) + 0.6), squeeze=False, sharex=True)
    for ax, pr in zip(axes[:, 0], profiles, strict=True):
        for _, prm, s in runs:
            if prm.get("profile") != pr:
                continue
            th = prm["theta0"]
            x, y = _arr(s["profile_x"]), _arr(s["profile_y"])
            surf = np.asarray(s["profile_surface"], bool)
            ax.scatter(x[~surf], y[~surf], s=1.0, color=colors[th], alpha=0.15, lw=0)
            ax.scatter(x[surf], y[surf], s=4.0, color=colors[th], lw=0, label=f"θ0 = {th:g}°")
            R, t = s["R_eq_over_R0"], math.radians(th)
            phi = np.linspace(-(math.pi - t), math.pi - t, 200) if th > 0 else []
            yc = -R * math.cos(t)
            ax.plot(R * np.sin(phi), yc + R * np.cos(phi), color=colors[th], lw=0.8, ls="--")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_aspect("equal")
        ax.set_ylim(bottom=-0.15)
        ax.set_ylabel("y / R0")
        ax.set_title(f"relaxed drops, profile '{pr}' (dashed: ideal cap of the same volume)", fontsize=9)
        ax.legend(fontsize=7, loc="upper right", ncol=len(thetas), markerscale=2)
    axes[-1, 0].set_xlabel("x / R0")
    fig.tight_layout()
    cm.save_figure(fig, outdir / "contact_angle_profiles.png", paths)

    # Fig. 2: θ(t) for 30° and 60° (all θ0 if those are absent, e.g. at smoke)
    fig, axes = plt.subplots(1, len(profiles), figsize=(4.6 * len(profiles), 3.4), squeeze=False)
    for ax, pr in zip(axes[0], profiles, strict=True):
        have = sorted({prm["theta0"] for _, prm, _ in runs if prm.get("profile") == pr})
        pick = [th for th in (30.0, 60.0) if th in have] or have
        for _, prm, s in runs:
            if prm.get("profile") != pr or prm["theta0"] not in pick:
                continue
            th = prm["theta0"]
            t = _arr(s["t_tcap"])
            reg = np.nanmean(np.vstack([_arr(s["theta_reg_left"]), _arr(s["theta_reg_right"])]), axis=0)
            ax.plot(t, _arr(s["theta_fit"]), color=colors[th], label=f"{th:g}°: circle fit")
            ax.plot(t, _arr(s["theta_cap"]), color=colors[th], ls="--", lw=0.8, label=f"{th:g}°: cap")
            ax.plot(t, reg, color=colors[th], ls=":", lw=0.8, label=f"{th:g}°: regression (paper)")
            ax.axhline(th, color=colors[th], lw=0.5, alpha=0.6)
        for _, prm, s in from_cap:
            th = prm["theta0"]
            if prm.get("profile") == pr and th in pick:
                ax.plot(_arr(s["t_tcap"]), _arr(s["theta_fit"]), color=colors[th], ls="-.", lw=1.4,
                        label=f"{th:g}°: circle fit, from the {th:g}° cap")
        ax.set_xlabel("t / t_cap")
        ax.set_ylabel("θ [deg]")
        ax.set_title(f"contact angle vs time, profile '{pr}'", fontsize=9)
        ax.legend(fontsize=6)
    fig.tight_layout()
    cm.save_figure(fig, outdir / "contact_angle_theta_t.png", paths)

    # summary: measured vs target angle, each method, each profile
    metrics = result.get("metrics") or {}
    fig, ax = plt.subplots(figsize=(4.6, 4.2))
    marks = {"theta_fit": "o", "theta_cap": "s", "theta_regression": "x"}
    for j, pr in enumerate(profiles):
        for name, mk in marks.items():
            xs, ys = [], []
            for label, prm, _s in runs:
                m = metrics.get(f"{label}/{name}") or metrics.get(name) or {}
                if prm.get("profile") == pr and isinstance(m.get("measured"), int | float):
                    xs.append(prm["theta0"] + (j - 0.5) * 2.0)
                    ys.append(m["measured"])
            if xs:
                ax.scatter(xs, ys, marker=mk, color=f"C{j}", s=22, label=f"{pr}: {name.split('_', 1)[1]}")
    ax.plot([0, 180], [0, 180], "k-", lw=0.6)
    ax.fill_between([0, 180], [-5, 175], [5, 185], color="0.85", zorder=0, label="±5°")
    ax.set_xlim(0, 180)
    ax.set_ylim(0, 180)
    ax.set_xlabel("θ0 (target) [deg]")
    ax.set_ylabel("measured θ [deg]")
    ax.legend(fontsize=6)
    fig.tight_layout()
    cm.save_figure(fig, outdir / "contact_angle_summary.png", paths)
    return paths
