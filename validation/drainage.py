"""A drop impacts a pair of fixed hydrophilic spheres, drains through the gap and leaves a bridge (3D).

A liquid drop falls onto two fixed spheres side by side, is pushed by its inertia through the gap between
them, forms a "Y" below the grains, then the wetting grains pull the forked liquid back up while its
lower stem thins and ruptures; the drained part falls away and a bridge of finite volume stays between the
grains (paper Fig. 6 a–f: penetration, Y-shape, straightening, stem rupture, detached bridge). The paper
shows this qualitatively; the quantity of interest is the retained bridge volume, here measured as a
fraction of the drop and in units of R³ (R the grain radius), with the total liquid volume balance
(bridge + drained + on each grain) and the times of the stages.

Reference: P. Nair, T. Pöschel, "Dynamic capillary phenomena using Incompressible SPH", Powders and Grains
2017, EPJ Web of Conferences 140, 09003 (2017), §3.4, Fig. 6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from validation import _common as cm
from validation.protocol import Tolerance, params_to_dict

NAME = "drainage"
REFERENCE = (
    "P. Nair, T. Pöschel, Dynamic capillary phenomena using Incompressible SPH, Powders and Grains 2017, "
    "EPJ Web Conf. 140, 09003 (2017), §3.4, Fig. 6"
)

ASSUMPTIONS = [
    "From the paper: two spheres of diameter 50 μm (the grains of §3.3), fixed, hydrophilic; a larger drop "
    "impacts them from above and drains through. Everything else is our choice, stated here.",
    "Liquid: water, ρ = 1000 kg/m³, μ = 1 mPa s, σ = 0.071 N/m (the liquid of §3.3).",
    "Drop: a sphere of radius R_d = R = 25 μm (2.5 R³ of liquid, 61 times the §3.3 drop), centred above the "
    "middle of the gap, its lowest point r_c + dx above the grains' tops, falling at v0 = 5 m/s "
    "(We = ρ v0² 2R_d/σ = 17.6, Oh = μ/√(ρσR_d) = 0.024): at We ≈ 1 the Laplace pressure of the bulge "
    "emerging below a gap of a few μm (≈ 2σ/(g/2)) exceeds the drop's dynamic pressure and it would not "
    "drain; at We ≈ 18 it does.",
    "Gap between the sphere surfaces g = R/2 = 12.5 μm; contact angle θ = 30° (Young's eq. 6, wetting='young': "
    "the engine's θ(β) maps are measured on fixed walls with their share of the liquid pressure, which the "
    "grains' shells do not carry). The grains' wall pressure (Adami's with the pairwise term, pressure.py) made a "
    "flat 2D wall of eq. 6's 30° read 46–49° in every geometry measured (2026-12-13/14, docs/measurements.md, "
    "the wetting note): expect the grains to wet less than 30°.",
    "Gravity 9.81 m/s² downwards (Bond number ρ g R²/σ = 9e-5: inertia and capillarity dominate).",
    "Grain shells: the full spheres (the liquid wraps them), thickness max(r_c, 2h).",
    "Resolution: dx = 2.5 μm at ci (R/dx = 10, R_d/r_c = 1.7 with the default smooth profile: coarse), "
    "1.25 μm at paper, where 2.5 μm is rerun beside it for the convergence check; smoke: 4 μm, 10 steps.",
    "Liquid clusters: particles linked when closer than 2 dx; a cluster touches a grain when one of its "
    "particles lies within R + 2 dx of the grain's centre. Bridge = the liquid in clusters touching both "
    "grains; drained = clusters touching none whose centroid is below the grains' centre plane; the rest "
    "of the free clusters are satellites.",
    "Stage times, from the first liquid–grain contact: penetration = first liquid in the gap below the "
    "centre plane; Y-shape = first liquid below the grains' bottoms (z < −R); stem rupture = first sample "
    "with a drained cluster of ≥ 5 % of the drop; detached bridge = first sample after the stem rupture "
    "from which the bridge volume stays within 2 % of its final value.",
    "Run time t_end = 60 μs after the launch at ci (≈ 12 transit times 2R_d/v0), chosen before the run.",
    "Volume: particle count × dx³ for the fractions. The balance metric is (particles outside the grains "
    "/ N) × ρ̄(first step) / ρ̄(end) − 1, ρ̄ the mean summation density of the liquid particles with no "
    "free-surface particle within 2h (a full kernel support): it fails by a leak into the grains or by "
    "compression.",
]


@dataclass(frozen=True)
class Params:
    grain_diameter: float = 50e-6  # [m]
    gap_over_r: float = 0.5  # surface gap between the spheres / R
    drop_radius_over_r: float = 1.0  # R_d / R
    v0: float = 5.0  # drop speed at launch, downwards [m/s]
    rho: float = 1000.0  # [kg/m³]
    mu: float = 1.0e-3  # [Pa s]
    sigma: float = 0.071  # [N/m]
    theta0: float = 30.0  # contact angle on the grains [deg]
    wetting: str = "young"  # β = s_sl/s_ll by Young's eq. 6 (see ASSUMPTIONS); "calibrated": the θ(β) map
    g: float = 9.81  # [m/s²]
    dx: float = 2.5e-6  # particle spacing [m]
    profile: str = "smooth"
    t_end: float = 60e-6  # simulated time [s]
    sample_dt: float = 0.5e-6  # [s]
    link_dx: float = 2.0  # cluster link radius [dx]
    touch_dx: float = 2.0  # grain-contact distance beyond R [dx]
    stem_fraction: float = 0.05  # smallest drained cluster that marks the stem rupture (fraction of the drop)
    vtu_frames: int = 30
    checkpoint_samples: int = 10  # a checkpoint in the run's folder every this many samples (0: none): a killed
    # run started again on its folder resumes (taichi_isph.resume)
    max_steps: int = 0  # stop after this many steps (0: no limit; smoke only)
    dt_safety: float = 1.0

    def __post_init__(self):
        checks = [
            ("grain_diameter", self.grain_diameter > 0, "grain_diameter > 0 m"),
            ("gap_over_r", 0.0 < self.gap_over_r < 4.0, "0 < gap_over_r < 4"),
            ("drop_radius_over_r", 0.1 < self.drop_radius_over_r < 4.0, "0.1 < drop_radius_over_r < 4"),
            ("v0", self.v0 >= 0, "v0 >= 0 m/s"),
            ("rho", self.rho > 0, "rho > 0"),
            ("mu", self.mu > 0, "mu > 0"),
            ("sigma", self.sigma > 0, "sigma > 0"),
            ("theta0", 0.0 < self.theta0 < 180.0, "0 < theta0 < 180"),
            ("wetting", self.wetting in ("young", "calibrated"), "'young' or 'calibrated'"),
            ("g", self.g >= 0, "g >= 0"),
            ("dx", 0 < self.dx <= 0.1 * self.grain_diameter, "0 < dx <= grain_diameter/10"),
            ("profile", self.profile in ("smooth", "cosine"), "'smooth' or 'cosine'"),
            ("t_end", self.t_end > 0, "t_end > 0 s"),
            ("sample_dt", self.sample_dt > 0, "sample_dt > 0 s"),
            ("link_dx", 1.0 < self.link_dx < 4.0, "1 < link_dx < 4"),
            ("touch_dx", 0.0 < self.touch_dx < 6.0, "0 < touch_dx < 6"),
            ("stem_fraction", 0.0 < self.stem_fraction < 1.0, "0 < stem_fraction < 1"),
            ("vtu_frames", self.vtu_frames >= 0, "vtu_frames >= 0"),
            ("checkpoint_samples", self.checkpoint_samples >= 0, "checkpoint_samples >= 0 (0: none)"),
            ("max_steps", self.max_steps >= 0, "max_steps >= 0"),
            ("dt_safety", 0 < self.dt_safety <= 4, "0 < dt_safety <= 4"),
        ]
        cm.check_params(self, checks)


TIERS = {
    "smoke": {"dx": 4.0e-6, "max_steps": 10, "vtu_frames": 0},
    "ci": {"dx": 2.5e-6},
    "paper": {},
}
VARIANTS = {
    "paper": [{"label": "dx=2.5um", "dx": 2.5e-6}, {"label": "dx=1.25um", "dx": 1.25e-6}],
}


# NaN until their stage has happened (a smoke run stops long before contact)
EVENT_METRICS = {"t_contact_us", "t_penetration_us", "t_y_shape_us", "t_stem_rupture_us", "t_detached_us"}


def weber(p: Params) -> float:
    return p.rho * p.v0**2 * 2.0 * p.drop_radius_over_r * 0.5 * p.grain_diameter / p.sigma


# -- set-up ----------------------------------------------------------------------------------------


def layout(p: Params):
    """(bodies, params, (x, kind, body, v), info): grains at (±(R + g/2), 0, 0), held; the drop above the gap,
    falling; the particles not yet in a Simulation (a resumed run takes them from its checkpoint)."""
    from taichi_isph import geometry
    from taichi_isph.params import SimParams
    from taichi_isph.particles import LIQUID
    from taichi_isph.rigid import Grain, RigidBodies

    R = 0.5 * p.grain_diameter
    Rd = p.drop_radius_over_r * R
    xc = R + 0.5 * p.gap_over_r * R
    base = dict(dim=3, dx=p.dx, rho0=p.rho, mu=p.mu, sigma=p.sigma, theta_deg=p.theta0, wetting=p.wetting,
                gravity=(0.0, 0.0, -p.g), profile=p.profile, dt_safety=p.dt_safety,
                periodic=(False, False, False))
    probe = SimParams(**base, domain_lo=(0.0,) * 3, domain_hi=(1.0,) * 3)
    zc = R + probe.rc + p.dx + Rd
    drop = geometry.ball((0.0, 0.0, zc), Rd, p.dx)
    grains = [Grain((-xc, 0.0, 0.0), R, 1000.0, fixed=True), Grain((xc, 0.0, 0.0), R, 1000.0, fixed=True)]
    bodies = RigidBodies(grains)
    span = xc + R + 4.0 * Rd
    lo, hi = (-span, -span, -12.0 * R), (span, span, zc + 2.0 * Rd)
    params = SimParams(**base, domain_lo=lo, domain_hi=hi)
    xb, kb, bb = bodies.particles(params)
    x = np.vstack([drop, xb])
    kind = np.r_[np.full(len(drop), LIQUID, np.int32), kb]
    body = np.r_[np.full(len(drop), -1, np.int32), bb]
    v = np.zeros_like(x)
    v[: len(drop), 2] = -p.v0
    centres = np.array([g.centre for g in grains], float)
    info = {"R": R, "Rd": Rd, "centres": centres, "n_liquid": len(drop), "gap": p.gap_over_r * R}
    return bodies, params, (x, kind, body, v), info


def build(p: Params):
    """(sim, info): :func:`layout` in a Simulation."""
    from taichi_isph.simulation import Simulation

    bodies, params, (x, kind, body, v), info = layout(p)
    return Simulation(params, x, kind, v=v, body=body, bodies=bodies), info


# -- measurement -----------------------------------------------------------------------------------


def classify(x: np.ndarray, centres: np.ndarray, R: float, p: Params) -> dict:
    """Particle counts: bridge (clusters touching both grains), on grain 0 / 1 only, drained (free clusters
    below the centre plane), satellites (other free clusters), the largest drained cluster, and the
    particles inside a grain."""
    from taichi_isph import observers as o

    lab, size, touches, inside = o.cluster_contacts(x, p.link_dx * p.dx, centres, R, p.touch_dx * p.dx)
    t0, t1 = touches
    zc = np.bincount(lab, weights=x[:, 2], minlength=size.size) / np.maximum(size, 1)
    free = ~(t0 | t1)
    drained = free & (zc < 0.0)
    return {
        "bridge": int(size[t0 & t1].sum()),
        "grain0": int(size[t0 & ~t1].sum()),
        "grain1": int(size[t1 & ~t0].sum()),
        "drained": int(size[drained].sum()),
        "largest_drained": int(size[drained].max()) if np.any(drained) else 0,
        "satellites": int(size[free & ~drained].sum()),
        "inside": inside,
    }


def interior_density(state: dict, h: float, p: Params) -> float:
    """Mean summation density / ρ0 of the liquid particles with a full kernel support: no free-surface
    particle (observers.free_surface, grain particles counted as support) within 2h. NaN if none."""
    from scipy.spatial import cKDTree

    from taichi_isph import observers as o
    from taichi_isph.particles import LIQUID

    liq = state["kind"] == LIQUID
    x = state["x"][liq]
    surf = o.free_surface(x, p.dx, support=state["x"][~liq])
    if not np.any(surf):
        return math.nan
    d, _ = cKDTree(x[surf]).query(x, distance_upper_bound=2.0 * h)
    inner = ~np.isfinite(d)
    return float(state["rho"][liq][inner].mean()) / p.rho if np.any(inner) else math.nan


def _first(t: np.ndarray, mask: np.ndarray) -> float:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else math.nan


def _slice(x: np.ndarray, dx: float) -> np.ndarray:
    """Liquid particles of the lattice layers around the plane y = 0 (the plane of Fig. 6), (x, z)."""
    keep = np.abs(x[:, 1]) < dx
    return x[keep][:, [0, 2]]


def simulate(params: Params, outdir: Path, arch_info) -> dict:
    from taichi_isph.particles import LIQUID
    from taichi_isph.resume import WorkFolder
    from taichi_isph.simulation import Simulation

    p = params
    bodies, sim_params, (x0, kind0, body0, v0), info = layout(p)
    R, centres, n0 = info["R"], info["centres"], info["n_liquid"]
    outdir = Path(outdir)
    # the run's identity: every parameter but how often it checkpoints
    run = {k: v for k, v in params_to_dict(p).items() if k != "checkpoint_samples"}
    work = WorkFolder(outdir, run, p.checkpoint_samples, replace_other=True)
    sim = work.start(lambda: (Simulation(sim_params, x0, kind0, v=v0, body=body0, bodies=bodies), {}),
                     bodies=bodies)
    frame_dt = p.t_end / p.vtu_frames if p.vtu_frames else math.inf
    vtu, next_frame = cm.frame_series(outdir, work, sim, frame_dt) if p.vtu_frames else (None, math.inf)
    half_gap = 0.5 * info["gap"]

    def sample(_sim):
        st = sim.state()
        liq = st["kind"] == LIQUID
        x = st["x"][liq]
        c = classify(x, centres, R, p)
        if len(work.times) == 1:  # interior density after the first sample interval (ρ is first summed in step 1)
            work.extra["rho_ref"] = interior_density(st, sim.params.h, p)
        in_gap = np.abs(x[:, 0]) < half_gap
        d = min(float(np.linalg.norm(x - cc, axis=1).min()) for cc in centres)
        cut = _slice(x, p.dx)  # every sample's (Fig. 6's panels are chosen at the end)
        return {"t": sim.t, **{k: c[k] for k in ("bridge", "grain0", "grain1", "drained", "largest_drained",
                                                  "satellites", "inside")},
                "zmin_gap": float(x[in_gap, 2].min()) if np.any(in_gap) else math.inf,
                "zmin": float(x[:, 2].min()), "contact": bool(d < R + p.touch_dx * p.dx),
                "slice_x_um": cm.rounded(1e6 * cut[:, 0], 5), "slice_z_um": cm.rounded(1e6 * cut[:, 1], 5)}

    if not work.times:
        work.record(sim, sample)
    while sim.t < p.t_end - 1e-15:
        if vtu is not None and sim.t >= next_frame - 1e-15:
            vtu.add(sim.t, *sim.vtu_fields())
            next_frame = sim.t + frame_dt
        left = None if not p.max_steps else max(p.max_steps - sim.steps, 0)
        if left == 0:
            break
        sim.run(min(sim.t + p.sample_dt, p.t_end), max_steps=left, progress=False)
        work.take(sim, sample)
    if vtu is not None:
        vtu.add(sim.t, *sim.vtu_fields())
    work.finish()
    s, rho_ref = work.series, work.extra.get("rho_ref", math.nan)

    t = np.asarray(s["t"])
    frac = {k: np.asarray(s[k], float) / n0 for k in ("bridge", "grain0", "grain1", "drained", "satellites")}
    t_contact = _first(t, np.asarray(s["contact"]))
    t_pen = _first(t, np.asarray(s["zmin_gap"]) < 0.0)
    t_y = _first(t, np.asarray(s["zmin"]) < -R)
    t_stem = _first(t, np.asarray(s["largest_drained"]) >= p.stem_fraction * n0)
    vb_end = float(frac["bridge"][-1])
    t_det = math.nan
    if math.isfinite(t_stem):
        ok = np.abs(frac["bridge"] - vb_end) <= 0.02 * max(vb_end, 1e-12)
        after = t >= t_stem
        # the first sample after the stem rupture from which the bridge volume stays within 2 %
        bad = np.flatnonzero(after & ~ok)
        cand = np.flatnonzero(after)
        start = bad[-1] + 1 if bad.size else (cand[0] if cand.size else len(t))
        t_det = float(t[start]) if start < len(t) else math.nan
    since = (lambda tt: 1e6 * (tt - t_contact)) if math.isfinite(t_contact) else (lambda tt: math.nan)
    V0 = n0 * p.dx**3
    inside = float(s["inside"][-1])
    balance = (n0 - inside) / n0 * rho_ref / interior_density(sim.state(), sim.params.h, p) - 1.0
    metrics = {
        "bridge_fraction": vb_end,
        "bridge_volume_R3": vb_end * V0 / R**3,
        "drained_fraction": float(frac["drained"][-1]),
        "grain0_fraction": float(frac["grain0"][-1]),
        "grain1_fraction": float(frac["grain1"][-1]),
        "satellite_fraction": float(frac["satellites"][-1]),
        "volume_balance": balance,
        "liquid_inside_grains": inside,
        "t_contact_us": 1e6 * t_contact,
        "t_penetration_us": since(t_pen),
        "t_y_shape_us": since(t_y),
        "t_stem_rupture_us": since(t_stem),
        "t_detached_us": since(t_det),
        "drained": float(math.isfinite(t_stem)),
        "weber": weber(p),
        "drop_volume_R3": V0 / R**3,
        "n_liquid": float(n0),
        "n_particles": float(sim.n),
        "steps": float(sim.steps),
        "t_end_us": 1e6 * sim.t,
    }
    # the six panels of Fig. 6: launch, penetration, Y-shape, stem rupture, detached, end
    times = {"launch": 0.0, "penetration": t_pen, "Y-shape": t_y, "stem rupture": t_stem,
             "detached": t_det, "end": t[-1]}
    panels = {}
    for name, tt in times.items():
        if math.isfinite(tt):
            i = int(np.argmin(np.abs(t - tt)))
            panels[name] = {"t_us": 1e6 * s["t"][i], "x_um": s["slice_x_um"][i], "z_um": s["slice_z_um"][i]}
    series = {
        "t_us": cm.rounded(1e6 * t, 5),
        **{f"{k}_fraction": cm.rounded(v, 5) for k, v in frac.items()},
        "R_um": 1e6 * R,
        "centres_um": (1e6 * centres).round(4).tolist(),
        "panels": panels,
    }
    return {"metrics": metrics, "series": series, "diagnostics": sim.diagnostics(), "resume": work.summary()}


def reference(params: Params) -> dict:
    return {"volume_balance": 0.0, "liquid_inside_grains": 0.0}


_BASIS_V = "issue: bridge + drained + on each grain conserved to 1 % of the initial volume"
_BASIS_IN = "no liquid particle may enter a grain (a leak would carry liquid volume away)"
_BASIS_CONV = "issue: the bridge volume at two resolutions differs by ≤ 10 % at paper"
TOLERANCES = {
    "smoke": {},
    "ci": {"volume_balance": Tolerance("abs", 0.01, _BASIS_V),
           "liquid_inside_grains": Tolerance("abs", 0.0, _BASIS_IN)},
    "paper": {"volume_balance": Tolerance("abs", 0.01, _BASIS_V),
              "liquid_inside_grains": Tolerance("abs", 0.0, _BASIS_IN),
              "combined/bridge_convergence": Tolerance("abs", 0.10, _BASIS_CONV)},
}


def combine(measured: dict) -> tuple[dict, dict]:
    """Cross-variant metrics of the paper tier: the relative change of the bridge volume between the two
    resolutions, |V(1.25 μm) − V(2.5 μm)| / V(1.25 μm)."""
    fine, coarse = measured.get("dx=1.25um", {}), measured.get("dx=2.5um", {})
    if "bridge_fraction" not in fine or "bridge_fraction" not in coarse:
        return {}, {}
    vf, vc = fine["bridge_fraction"], coarse["bridge_fraction"]
    conv = abs(vf - vc) / vf if vf else math.inf
    return {"bridge_convergence": conv}, {"bridge_convergence": 0.0}


def figures(result: dict, outdir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    outdir = Path(outdir)
    paths = []
    series = {k: v for k, v in (result.get("series") or {}).items() if v and v.get("panels")}
    if not series:
        return paths
    label, s = list(series.items())[-1]
    names = list(s["panels"])
    fig, axes = plt.subplots(1, len(names), figsize=(2.4 * len(names), 3.4), squeeze=False)
    R = s["R_um"]
    for ax, name in zip(axes[0], names, strict=True):
        pn = s["panels"][name]
        for c in s["centres_um"]:
            ax.add_patch(Circle((c[0], c[2]), R, color="0.6", zorder=0))
        ax.scatter(pn["x_um"], pn["z_um"], s=1.0, c="tab:blue", lw=0)
        ax.set_xlim(-2.2 * R, 2.2 * R)
        ax.set_ylim(-4.0 * R, 3.5 * R)
        ax.set_aspect("equal")
        ax.set_title(f"{name}\nt = {pn['t_us']:.1f} μs", fontsize=8)
        ax.set_xlabel("x [μm]")
    axes[0][0].set_ylabel("z [μm] (slice y ≈ 0)")
    fig.suptitle(f"drainage through two grains ({label})", fontsize=9)
    fig.tight_layout()
    cm.save_figure(fig, outdir / "drainage_stages.png", paths)

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for i, (lab, ss) in enumerate(series.items()):
        t = np.asarray(ss["t_us"], float)
        ax.plot(t, ss["bridge_fraction"], color=f"C{i}", label=f"bridge ({lab})")
        ax.plot(t, ss["drained_fraction"], color=f"C{i}", ls="--", label=f"drained ({lab})")
    ax.set_xlabel("t [μs]")
    ax.set_ylabel("volume / drop volume")
    ax.legend(fontsize=7)
    fig.tight_layout()
    cm.save_figure(fig, outdir / "drainage_volume_t.png", paths)
    return paths
