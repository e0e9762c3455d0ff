"""Head-on collision of a dry and a wet sphere at 5 m/s: bridge formation, rupture, restitution (3D).

Two glass spheres of diameter 50 μm; a drop of ≈ 1072 μm³ sits on one of them (the "wet" sphere, at rest)
on the side facing the other (the "dry" sphere), which approaches head-on at 5 m/s. The drop is squeezed
between the grains, they touch (DEM contact on the analytic surfaces) and rebound, the liquid forms a bridge
that is stretched and ruptures, leaving liquid on both grains and satellite droplets in between (paper
Fig. 4). The energy lost to viscous flow and to the bridge's surface energy sets the wet restitution
coefficient e = −V̂r(∞), V̂r = relative velocity along the line of centres over its initial value (paper
Fig. 5: e ≈ 0.825). References for the comparison: the Stokes number St = 8 ρ_s u₀ a/(9 μ) (u₀ = half the
approach speed) and the critical St* = (1 + 1/e_dry) ln(h_film/h_a) of Ennis, Tardos & Pfeffer (1991,
Powder Technol. 65, 257); the static rupture distance of a bridge of volume V between equal spheres,
S_c = (1 + θ/2) V^{1/3} (Lian, Thornton & Adams 1993, J. Colloid Interface Sci. 161, 138) and
S_c/R = (1 + θ/2)(V*^{1/3} + 0.1 V*^{2/3}), V* = V/R³ (Willett, Adams, Johnson & Seville 2000, Langmuir 16,
9396). A bridge pulled apart at m/s ruptures later than the static criterion (the paper's point, citing a
CFD study): the comparison is reported, not judged.

Reference: P. Nair, T. Pöschel, "Dynamic capillary phenomena using Incompressible SPH", Powders and Grains
2017, EPJ Web of Conferences 140, 09003 (2017), §3.3, Figs. 4–5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from validation import _common as cm
from validation.protocol import Tolerance, params_to_dict

NAME = "collision"
REFERENCE = (
    "P. Nair, T. Pöschel, Dynamic capillary phenomena using Incompressible SPH, Powders and Grains 2017, "
    "EPJ Web Conf. 140, 09003 (2017), §3.3, Figs. 4-5"
)

ASSUMPTIONS = [
    "From the paper: sphere diameter 50 μm, drop volume 1072 μm³, μ = 0.001 Pa s, σ = 0.071 N/m, approach "
    "speed 5 m/s, the dry sphere moving, the wet one at rest, head-on.",
    "Liquid density 1000 kg/m³ (water; not stated in the paper).",
    "Grain density 2500 kg/m³ (glass; not stated): it sets the grains' inertia, hence St = 139.",
    "Dry restitution e_dry = 1 (elastic linear spring–dashpot on the analytic spheres, frictionless, "
    "stiffness giving a 1 % overlap at 5 m/s; physics.md §7): every loss in e comes from the liquid. "
    "The paper does not say how its grains touch.",
    "Contact angle θ = 60° on both grains (not stated; hydrophilic and still a drop several particles high "
    "at ci), Young's eq. 6 for the adhesion (wetting='young', the paper's relation): the engine's θ(β) maps are "
    "measured on fixed walls with their share of the liquid pressure, and the grains' shells carry another wall "
    "pressure (Adami's form with the pairwise term, pressure.py), so no map applies to them. "
    "The 2D sessile drops read 66.8° for 60° with eq. 6 (contact_angle, wetting=young): that error carries over.",
    "Initial drop: the equilibrium spherical lens of that volume and angle on the wet sphere "
    "(geometry.lens_on_sphere), on the side facing the dry sphere, relaxed for relax_tcap capillary times "
    "t_cap = √(ρ R_d³/σ) with both grains held, then the dry sphere is launched.",
    "Initial surface gap: the drop's apex height + r_c + dx, so that the dry grain starts outside the "
    "pairwise range of the liquid.",
    "Grain shells: only a cap of half-angle cap_half_angle = 60° facing the other grain is built (the "
    "wetted cap is 21.5° and the liquid stays near the line of centres); the rest of each grain is the "
    "analytic sphere of the DEM contact (physics.md §7).",
    "Resolution: dx = 1 μm at ci (R_d/dx = 9.3, drop apex 6 dx, r_c = 6 dx with the default smooth "
    "profile: the drop is about one pairwise range thick, below the 2.5 r_c where the calibrated σ holds, "
    "validation/laplace.py), 0.5 μm at paper; smoke: 2.5 μm and 15 steps (runs only).",
    "Liquid clusters: particles linked when closer than link_dx = 2 dx; a cluster touches a grain when one "
    "of its particles lies within R + 2 dx of the grain's centre. Bridge = a cluster touching both; "
    "rupture = the first sample (every 0.1 μs) after the bridge formed at which none does; satellites = "
    "clusters of ≥ satellite_min = 3 particles touching no grain.",
    "St* of Ennis et al. with h_film = the drop's initial apex height on the line of centres and h_a = dx "
    "(the liquid film between the grains is not resolved below one particle spacing).",
    "Viscosity: Morris (paper eq. 2), which conserves linear momentum: the total linear momentum of "
    "liquid + grains is checked (no gravity).",
]


@dataclass(frozen=True)
class Params:
    grain_diameter: float = 50e-6  # both spheres [m]
    grain_density: float = 2500.0  # glass [kg/m³] (paper: not stated)
    drop_volume: float = 1072e-18  # [m³] (paper: ≈ 1072 μm³)
    rho: float = 1000.0  # liquid density [kg/m³]
    mu: float = 1.0e-3  # [Pa s]
    sigma: float = 0.071  # [N/m]
    theta0: float = 60.0  # contact angle on both grains [deg]
    wetting: str = "young"  # β = s_sl/s_ll by Young's eq. 6 (see ASSUMPTIONS); "calibrated": the θ(β) map
    v0: float = 5.0  # approach speed of the dry sphere [m/s]
    e_dry: float = 1.0  # dry restitution of the DEM contact
    dx: float = 1.0e-6  # particle spacing [m]
    profile: str = "smooth"  # pairwise profile
    cap_half_angle: float = 60.0  # half-angle of the shell cap built on each grain [deg]
    relax_tcap: float = 5.0  # drop relaxation with both grains held [t_cap]
    post_rupture: float = 1.0e-6  # run on after the rupture [s]
    t_max: float = 40.0e-6  # stop after this simulated time after the launch [s]
    sample_dt: float = 0.1e-6  # sampling interval [s]
    link_dx: float = 2.0  # cluster link radius [dx]
    touch_dx: float = 2.0  # grain-contact distance beyond R [dx]
    satellite_min: int = 3  # particles of the smallest satellite counted
    vtu_frames: int = 20  # VTU frames over the run (0: none)
    checkpoint_samples: int = 10  # a checkpoint in the run's folder every this many sample_dt (relaxation too; 0:
    # none): a killed run started again on its folder resumes (taichi_isph.resume)
    max_steps: int = 0  # stop after this many steps in all (0: no limit; smoke only)
    dt_safety: float = 1.0

    def __post_init__(self):
        checks = [
            ("grain_diameter", self.grain_diameter > 0, "grain_diameter > 0 m"),
            ("grain_density", self.grain_density > 0, "grain_density > 0 kg/m^3"),
            ("drop_volume", self.drop_volume > 0, "drop_volume > 0 m^3"),
            ("rho", self.rho > 0, "rho > 0"),
            ("mu", self.mu > 0, "mu > 0"),
            ("sigma", self.sigma > 0, "sigma > 0"),
            ("theta0", 0.0 < self.theta0 < 180.0, "0 < theta0 < 180"),
            ("wetting", self.wetting in ("young", "calibrated"), "'young' or 'calibrated'"),
            ("v0", self.v0 > 0, "v0 > 0 m/s"),
            ("e_dry", 0.0 < self.e_dry <= 1.0, "0 < e_dry <= 1"),
            ("dx", 0 < self.dx <= 0.1 * self.grain_diameter, "0 < dx <= grain_diameter/10"),
            ("profile", self.profile in ("smooth", "cosine"), "'smooth' or 'cosine'"),
            ("cap_half_angle", 0.0 < self.cap_half_angle <= 180.0, "0 < cap_half_angle <= 180"),
            ("relax_tcap", self.relax_tcap >= 0, "relax_tcap >= 0"),
            ("post_rupture", self.post_rupture >= 0, "post_rupture >= 0 s"),
            ("t_max", self.t_max > 0, "t_max > 0 s"),
            ("sample_dt", self.sample_dt > 0, "sample_dt > 0 s"),
            ("link_dx", 1.0 < self.link_dx < 4.0, "1 < link_dx < 4"),
            ("touch_dx", 0.0 < self.touch_dx < 6.0, "0 < touch_dx < 6"),
            ("satellite_min", self.satellite_min >= 1, "satellite_min >= 1"),
            ("vtu_frames", self.vtu_frames >= 0, "vtu_frames >= 0"),
            ("checkpoint_samples", self.checkpoint_samples >= 0, "checkpoint_samples >= 0 (0: none)"),
            ("max_steps", self.max_steps >= 0, "max_steps >= 0"),
            ("dt_safety", 0 < self.dt_safety <= 4, "0 < dt_safety <= 4"),
        ]
        cm.check_params(self, checks)


TIERS = {
    "smoke": {"dx": 2.5e-6, "max_steps": 15, "relax_tcap": 0.5, "vtu_frames": 0},
    "ci": {"dx": 1.0e-6},
    "paper": {"dx": 0.5e-6},
}

WET, DRY = 0, 1  # grain indices
# NaN until the bridge has ruptured (a smoke run stops long before)
EVENT_METRICS = {"restitution_drift", "rupture_separation_um", "rupture_time_us", "rupture_over_willett"}


# -- analytical references -------------------------------------------------------------------------


def stokes(p: Params) -> float:
    """St = 8 ρ_s u₀ a / (9 μ), u₀ = v0/2, a = the sphere radius (Ennis et al. 1991)."""
    return 8.0 * p.grain_density * 0.5 * p.v0 * 0.5 * p.grain_diameter / (9.0 * p.mu)


def stokes_critical(p: Params, h_film: float) -> float:
    """St* = (1 + 1/e_dry) ln(h_film / h_a), h_a = dx (Ennis et al. 1991)."""
    return (1.0 + 1.0 / p.e_dry) * math.log(max(h_film / p.dx, 1.0))


def rupture_lian(p: Params, volume: float) -> float:
    """S_c = (1 + θ/2) V^{1/3} (Lian et al. 1993) [m]."""
    return (1.0 + 0.5 * math.radians(p.theta0)) * volume ** (1.0 / 3.0)


def rupture_willett(p: Params, volume: float) -> float:
    """S_c = R (1 + θ/2)(V*^{1/3} + 0.1 V*^{2/3}), V* = V/R³ (Willett et al. 2000) [m]."""
    R = 0.5 * p.grain_diameter
    vs = volume / R**3
    return R * (1.0 + 0.5 * math.radians(p.theta0)) * (vs ** (1.0 / 3.0) + 0.1 * vs ** (2.0 / 3.0))


# -- set-up ----------------------------------------------------------------------------------------


def _sim_params(p: Params, lo, hi):
    from taichi_isph.params import SimParams

    return SimParams(dim=3, dx=p.dx, rho0=p.rho, mu=p.mu, sigma=p.sigma, theta_deg=p.theta0, wetting=p.wetting,
                     gravity=(0.0, 0.0, 0.0), profile=p.profile, dt_safety=p.dt_safety,
                     domain_lo=tuple(lo), domain_hi=tuple(hi), periodic=(False, False, False))


def layout(p: Params):
    """(bodies, params, (x, kind, body), info): the wet grain at the origin with its drop on the −x side, the dry
    grain on −x, both held; the particles not yet in a Simulation (a resumed run takes them from its checkpoint)."""
    from taichi_isph import geometry
    from taichi_isph.particles import LIQUID
    from taichi_isph.rigid import Grain, RigidBodies

    R = 0.5 * p.grain_diameter
    probe = _sim_params(p, (0.0,) * 3, (1.0,) * 3)
    e = np.array([-1.0, 0.0, 0.0])  # from the wet grain towards the dry one
    liquid, lens = geometry.lens_on_sphere((0.0, 0.0, 0.0), R, e, p.drop_volume, p.theta0, p.dx)
    gap0 = lens["apex"] + probe.rc + p.dx
    c_dry = -(2.0 * R + gap0) * np.array([1.0, 0.0, 0.0])
    cos_cap = math.cos(math.radians(p.cap_half_angle))

    def facing(centre, towards):
        centre, towards = np.asarray(centre, float), np.asarray(towards, float)
        return lambda pts: ((pts - centre) @ towards) >= cos_cap * np.linalg.norm(pts - centre, axis=1)

    grains = [
        Grain((0.0, 0.0, 0.0), R, p.grain_density, fixed=True, region=facing((0, 0, 0), e)),
        Grain(tuple(c_dry), R, p.grain_density, fixed=True, region=facing(c_dry, -e)),
    ]
    bodies = RigidBodies(grains, restitution=p.e_dry, approach_speed=p.v0, max_overlap=0.01)
    # room for the rebound and the satellites: a grain diameter plus the distance v0 t_max that the faster grain
    # or a satellite (capillary speeds √(σ/ρR_drop) ≈ 3 m/s < v0) can travel. A particle beyond it is still found
    # (clamped into the edge cells), but the cell grid costs per cell, empty or not: at 40 R (until 2026-12-21)
    # the ci grid held 3.8e7 cells (1,900 per particle) and its passes took half of every step
    pad = 2.0 * R + p.v0 * p.t_max
    lo = (c_dry[0] - pad, -pad, -pad)
    hi = (pad, pad, pad)
    params = _sim_params(p, lo, hi)
    xb, kb, bb = bodies.particles(params)
    x = np.vstack([liquid, xb])
    kind = np.r_[np.full(len(liquid), LIQUID, np.int32), kb]
    body = np.r_[np.full(len(liquid), -1, np.int32), bb]
    info = {"R": R, "gap0": gap0, "lens": lens, "n_liquid": len(liquid), "volume": len(liquid) * p.dx**3}
    return bodies, params, (x, kind, body), info


def build(p: Params):
    """(sim, info): :func:`layout` in a Simulation."""
    from taichi_isph.simulation import Simulation

    bodies, params, (x, kind, body), info = layout(p)
    return Simulation(params, x, kind, body=body, bodies=bodies), info


# -- measurement -----------------------------------------------------------------------------------


def classify(x: np.ndarray, centres: np.ndarray, R: float, p: Params) -> dict:
    """Liquid clusters and their grain contacts: counts of particles in the bridge (touching both grains),
    on each grain only, in satellites (touching none, ≥ satellite_min particles) and in specks (smaller)."""
    from taichi_isph import observers as o

    _, size, touches, inside = o.cluster_contacts(x, p.link_dx * p.dx, centres, R, p.touch_dx * p.dx)
    t_wet, t_dry = touches[WET], touches[DRY]
    free = ~(t_wet | t_dry)
    return {
        "bridge": int(size[t_wet & t_dry].sum()),
        "wet": int(size[t_wet & ~t_dry].sum()),
        "dry": int(size[t_dry & ~t_wet].sum()),
        "satellites": int(np.count_nonzero(free & (size >= p.satellite_min))),
        "satellite_particles": int(size[free & (size >= p.satellite_min)].sum()),
        "specks": int(size[free & (size < p.satellite_min)].sum()),
        "inside_grains": inside,
    }


def _slice(x: np.ndarray, dx: float) -> np.ndarray:
    """Liquid particles of the two lattice layers around the plane z = 0 (the plane of Fig. 4)."""
    return x[np.abs(x[:, 2]) < dx][:, :2]


def simulate(params: Params, outdir: Path, arch_info) -> dict:
    from taichi_isph.resume import WorkFolder
    from taichi_isph.simulation import Simulation

    p = params
    bodies, sim_params, (x0, kind0, body0), info = layout(p)
    R = info["R"]
    outdir = Path(outdir)
    # the run's identity: every parameter but how often it checkpoints
    run = {k: v for k, v in params_to_dict(p).items() if k != "checkpoint_samples"}
    work = WorkFolder(outdir, run, p.checkpoint_samples, replace_other=True)
    sim = work.start(lambda: (Simulation(sim_params, x0, kind0, body=body0, bodies=bodies), {}), bodies=bodies)
    m_l = sim.params.mass
    tcap = math.sqrt(p.rho * info["lens"]["Rd"] ** 3 / p.sigma)
    frame_dt = (p.t_max / p.vtu_frames) if p.vtu_frames else math.inf
    chunk = p.checkpoint_samples * p.sample_dt or math.inf

    def run_to(t):
        left = None if not p.max_steps else max(p.max_steps - sim.steps, 0)
        if left == 0:
            return False
        sim.run(t, max_steps=left, progress=False)  # Δt is never cut at t: the chunks do not change the steps
        return True

    def momentum():
        st = sim.state()
        liq = st["kind"] == 0
        pl, _ = bodies.momentum()
        return pl + m_l * st["v"][liq].sum(axis=0)

    if "t_launch" not in work.extra:  # relaxation with both grains held, a checkpoint every chunk
        t_relax = p.relax_tcap * tcap
        while sim.t < t_relax and run_to(min(sim.t + chunk, t_relax)):
            if p.checkpoint_samples:
                work.save(sim)
        bodies.set_velocity(WET, (0.0, 0.0, 0.0))
        bodies.set_velocity(DRY, (p.v0, 0.0, 0.0))
        work.extra.update(t_launch=sim.t, p_start=momentum().tolist())
    t_launch, p_start = work.extra["t_launch"], np.asarray(work.extra["p_start"])
    s = work.series
    # the snapshots of Fig. 4 kept as the run goes (in work.extra, with its checkpoints): launch, the closest
    # approach, the last bridged sample (frozen at the rupture) and the end. A resumed run samples again what
    # followed its checkpoint, bit for bit, so a snapshot saved from one of those samples is the one it retakes
    snaps = work.extra.setdefault("snaps", {})

    def snapshot(x, g):
        return {"t_us": 1e6 * (sim.t - t_launch), "x_um": cm.rounded(1e6 * x[:, 0], 5),
                "y_um": cm.rounded(1e6 * x[:, 1], 5), "centres_um": (1e6 * g[:, :2]).round(4).tolist()}

    def ruptured_at(series):
        """The first sample without a bridge after one formed (NaN: not yet)."""
        b = np.asarray(series.get("bridge", []))
        formed = np.flatnonzero(b > 0)
        after = np.flatnonzero(b[formed[0]:] == 0) + formed[0] if formed.size else np.array([], int)
        return float(series["t"][after[0]]) if after.size else math.nan

    def sample(_sim):
        g = bodies.state()
        d = g["x"][WET] - g["x"][DRY]
        n = d / np.linalg.norm(d)
        x = sim.liquid_positions()
        c = classify(x, g["x"], R, p)
        sep = float(np.linalg.norm(d)) - 2.0 * R
        cut = _slice(x, p.dx)
        if not s:
            snaps["launch"] = snapshot(cut, g["x"])
        if sep < work.extra.get("closest_sep", math.inf):  # the first sample of the smallest separation
            snaps["closest"], work.extra["closest_sep"] = snapshot(cut, g["x"]), sep
        if c["bridge"] > 0 and math.isnan(ruptured_at(s)):
            snaps["rupture"] = snapshot(cut, g["x"])
        snaps["end"] = snapshot(cut, g["x"])
        return {"t": sim.t - t_launch, "vr": float((g["u"][DRY] - g["u"][WET]) @ n) / p.v0, "sep": sep,
                **{k: c[k] for k in ("bridge", "wet", "dry", "satellites", "satellite_particles", "specks")},
                "inside": c["inside_grains"]}

    if not s:
        work.record(sim, sample)
    vtu, next_frame = cm.frame_series(outdir, work, sim, frame_dt) if p.vtu_frames else (None, math.inf)
    while True:
        t_rupture = ruptured_at(s)
        stop_at = t_launch + p.t_max if math.isnan(t_rupture) else min(t_launch + p.t_max,
                                                                         t_launch + t_rupture + p.post_rupture)
        if sim.t >= stop_at - 1e-15:
            break
        if vtu is not None and sim.t >= next_frame - 1e-15:
            vtu.add(sim.t, *sim.vtu_fields())
            next_frame = sim.t + frame_dt
        if not run_to(min(sim.t + p.sample_dt, stop_at)):
            break
        work.take(sim, sample)
    if vtu is not None:
        vtu.add(sim.t, *sim.vtu_fields())
    p_end = momentum()
    work.finish()
    t_rupture = ruptured_at(s)

    t = np.asarray(s["t"])
    vr = np.asarray(s["vr"])
    sep = np.asarray(s["sep"])
    ruptured = math.isfinite(t_rupture)
    i_rup = int(np.searchsorted(t, t_rupture)) if ruptured else len(t) - 1
    post = vr[i_rup:] if ruptured else vr[-max(1, len(vr) // 10):]
    e_wet = float(-post[-1])
    h_film = info["lens"]["apex"]
    st, st_c = stokes(p), stokes_critical(p, h_film)
    vol = info["volume"]
    sc_w = rupture_willett(p, vol)
    last = {k: s[k][-1] for k in ("wet", "dry", "satellites", "satellite_particles", "specks", "inside", "bridge")}
    n_liq = info["n_liquid"]
    metrics = {
        "restitution": e_wet,
        "restitution_drift": float(post.max() - post.min()) if ruptured else math.nan,
        "ruptured": float(ruptured),
        "rupture_separation_um": 1e6 * float(sep[i_rup]) if ruptured else math.nan,
        "rupture_time_us": 1e6 * t_rupture if ruptured else math.nan,
        "rupture_lian_um": 1e6 * rupture_lian(p, vol),
        "rupture_willett_um": 1e6 * sc_w,
        "rupture_over_willett": float(sep[i_rup]) / sc_w if ruptured else math.nan,
        "min_separation_um": 1e6 * float(sep.min()),
        "satellites": float(last["satellites"]),
        "volume_wet_fraction": last["wet"] / n_liq,
        "volume_dry_fraction": last["dry"] / n_liq,
        "volume_satellites_fraction": last["satellite_particles"] / n_liq,
        "volume_bridge_fraction": last["bridge"] / n_liq,
        "volume_specks_fraction": last["specks"] / n_liq,
        "liquid_inside_grains": float(last["inside"]),
        "stokes": st,
        "stokes_critical": st_c,
        "momentum_error": float(np.linalg.norm(p_end - p_start) / np.linalg.norm(p_start)),
        "drop_volume_um3": 1e18 * vol,
        "drop_apex_um": 1e6 * h_film,
        "n_liquid": float(n_liq),
        "n_particles": float(sim.n),
        "steps": float(sim.steps),
        "t_run_us": 1e6 * (sim.t - t_launch),
    }
    series = {
        "t_us": cm.rounded(1e6 * t, 5),
        "vr": cm.rounded(vr, 5),
        "separation_um": cm.rounded(1e6 * sep, 5),
        "bridge": s["bridge"], "wet": s["wet"], "dry": s["dry"], "satellites": s["satellites"],
        "R_um": 1e6 * R,
        # Fig. 4: launch, closest approach, the last bridged sample before the rupture (if any), the end
        "snapshots": {k: snaps[k] for k in ("launch", "closest", "rupture", "end") if k in snaps and
                      (ruptured or k != "rupture")},
    }
    return {"metrics": metrics, "series": series, "diagnostics": sim.diagnostics(), "resume": work.summary()}


def reference(params: Params) -> dict:
    return {"restitution": 0.825, "momentum_error": 0.0, "liquid_inside_grains": 0.0}


_BASIS_E = "issue: e = 0.825 ± 0.05 at the paper's resolution (paper Fig. 5)"
_BASIS_P = "action = reaction in every liquid-grain force (physics.md §7); round-off and the DEM sub-steps only"
_BASIS_IN = "no liquid particle may enter a grain (a leak would carry liquid volume away)"
TOLERANCES = {
    "smoke": {},
    "ci": {"momentum_error": Tolerance("abs", 1e-8, _BASIS_P),
           "liquid_inside_grains": Tolerance("abs", 0.0, _BASIS_IN)},
    "paper": {"restitution": Tolerance("abs", 0.05, _BASIS_E),
              "momentum_error": Tolerance("abs", 1e-8, _BASIS_P),
              "liquid_inside_grains": Tolerance("abs", 0.0, _BASIS_IN)},
}

PAPER = {"restitution": 0.825, "satellites": 2.0}


def figures(result: dict, outdir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    outdir = Path(outdir)
    paths = []
    series = result.get("series") or {}
    s = next((v for v in series.values() if v and v.get("snapshots")), None)
    if s is None:
        return paths
    order = [k for k in ("launch", "closest", "rupture", "end") if k in s["snapshots"]]
    fig, axes = plt.subplots(1, len(order), figsize=(3.0 * len(order), 3.0), squeeze=False)
    R = s["R_um"]
    for ax, name in zip(axes[0], order, strict=True):
        snap = s["snapshots"][name]
        c = np.asarray(snap["centres_um"])
        mid = c.mean(axis=0)
        for cc in c:
            ax.add_patch(Circle(cc - mid, R, color="0.6", zorder=0))
        ax.scatter(np.asarray(snap["x_um"]) - mid[0], np.asarray(snap["y_um"]) - mid[1], s=1.5, c="tab:blue", lw=0)
        ax.set_xlim(-45, 45)
        ax.set_ylim(-30, 30)
        ax.set_aspect("equal")
        ax.set_title(f"{name}, t = {snap['t_us']:.2f} μs", fontsize=8)
        ax.set_xlabel("x [μm]")
    axes[0][0].set_ylabel("y [μm] (slice z ≈ 0)")
    fig.tight_layout()
    cm.save_figure(fig, outdir / "collision_snapshots.png", paths)

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    t = np.asarray(s["t_us"], float)
    ax.plot(t, -np.asarray(s["vr"], float), label="−V̂r (ours)")
    ax.axhline(0.825, color="k", ls="--", lw=0.8, label="paper e ≈ 0.825")
    e = (result.get("metrics") or {})
    e_key = next((k for k in e if k.endswith("restitution")), None)
    if e_key and e[e_key].get("measured") is not None:
        ax.axhline(e[e_key]["measured"], color="C0", ls=":", lw=0.8, label=f"ours e = {e[e_key]['measured']:.3f}")
    ax.set_xlabel("t after launch [μs]")
    ax.set_ylabel("−V̂r = −(relative normal velocity)/v0")
    ax.legend(fontsize=7)
    fig.tight_layout()
    cm.save_figure(fig, outdir / "collision_vr.png", paths)
    return paths
