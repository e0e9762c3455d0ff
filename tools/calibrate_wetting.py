"""Measure the equilibrium contact angle θ(β) against the adhesion ratio β = s_sl/s_ll, and store it.

    python tools/calibrate_wetting.py [--only smooth-2d ...] [--betas 0.35 0.2] [--jobs 2]
    python tools/calibrate_wetting.py --only smooth-3d --betas 0.92 --out points/   (one job per β, e.g. on a cluster;
        each point checkpoints to points/<set>_<β>.work/ every 0.5 t_cap: the same command, rerun, resumes it)
    python tools/calibrate_wetting.py --only smooth-3d --merge points/smooth-3d_0.92.json ...   (then store them)

Why (physics.md §11): Young's relation s_sl = s_ll (1 + cos θ)/2 (paper eq. 6) assumes that cohesion and adhesion
scale alike with s. The liquid's σ is lowered by the symmetric pressure gradient acting on its bulk pressure (σ_eff
≈ 0.5 σ_mean-field, calibrated), and the walls' pressure (pressure.py: the share β_w of the liquid's, plus the
hydrostatic extrapolation) is only an approximation of that interaction, so eq. 6 is off by −5° at 30° to +35° at
150° (the map below; with the earlier wall pressure, which extrapolated the pairwise acceleration instead, a 30°
wall read ≈ 46°). As for σ, the map is *measured*, and on a geometry that no validation case uses: a 2D liquid bridge
between two plates 30 dx apart (scenarios.plate_bridge; in 3D its extrusion over 14 dx of periodic depth, 30 dx apart
on the wetting side and 20 dx beyond, set smooth-3d; μ = 0.02 Pa s, 10 capillary times of R = gap/2, both menisci's
arc-fit angle from observers.contact_angle_bridge averaged over the last third), at fixed β values, none of them set
for a validation angle (until 2026-12-18 μ = 0.005 Pa s for 5 t_cap, at which the hydrophobic bridges sloshed by
±8–24°). capillary.wetting_ratio() inverts it by monotone interpolation in cos θ. The sessile drops of
validation/contact_angle.py, the single-wall menisci of validation/capillary_rise.py then verify it. Each entry
records its command.
"""

import argparse
import contextlib
import datetime
import json
import math
import multiprocessing
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


BETAS = (0.95, 0.92, 0.89, 0.86, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.25, 0.2, 0.15)
# the local wall pressure reads ≈ 24° more at the same β up to 90° (docs/measurements.md): β ≤ 1 spans θ ≥ 42° there
BETAS_LOCAL = (1.0, 0.96, 0.92, 0.88, 0.84, 0.8, 0.75, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2)
GAP_DX = 30
MU = 0.02  # [Pa s]
T_CAPS = 10.0
# Only the engine default is calibrated: the paper's cosine profile runs with Young's eq. 6, as in the
# paper (its measured θ(β), pinned, is kept in tools/wetting_cosine_2d.json for the record).
# 3D (docs/measurements.md, "A 3D plate bridge"): eq. 6's 30° wall (β = 0.933) reads 19.8° on a 3D bridge and
# 24–26° on the 2D ones, so 3D has its own map; the points span 30–150° with a margin on both ends
BETAS_3D = (0.92, 0.86, 0.8, 0.7, 0.6, 0.5, 0.35, 0.2)
# The 3D bridges' gap (docs/measurements.md, "The wetting angle's finite-size dependence"): at β = 0.898 bridges of
# 14 / 20 / 30 dx read 34.9 / 29.4 / 24.3°, the 30 dx one (5 r_c, the 2D map's gap in r_c) what the sessile drop
# reads; so 30 dx on the wetting side, β ≥ 0.86. Below it 20 dx (3.3 r_c, a third of the cost): there 14 and
# 20 dx agree within their scatter (β = 0.759: 56.5 ± 6.2 / 58.6 ± 2.5°; β = 0.404: 120.3° at 14 dx, the map's 120°).
GAP_DX_3D, GAP_DX_3D_NARROW, WIDE_FROM_BETA_3D = 30, 20, 0.86


def gap_3d(beta: float) -> int:
    """The 3D map's bridge gap [dx] at β."""
    return GAP_DX_3D if beta >= WIDE_FROM_BETA_3D else GAP_DX_3D_NARROW


class WettingSet(NamedTuple):
    name: str
    dim: int
    profile: str
    rc_over_dx: float
    h_over_dx: float
    wall_pressure: str  # SimParams.wall_pressure
    gap: Callable[[float], int]  # the bridge gap [dx] at β
    betas: tuple


SETS = [WettingSet("smooth-2d", 2, "smooth", 6.0, 2.0, "solved", lambda beta: GAP_DX, BETAS),
        WettingSet("smooth-2d-local", 2, "smooth", 6.0, 2.0, "local", lambda beta: GAP_DX, BETAS_LOCAL),
        WettingSet("smooth-3d", 3, "smooth", 6.0, 2.0, "solved", gap_3d, BETAS_3D)]


def point_stem(entry: WettingSet, beta: float) -> str:
    """``--out``'s name of a point: DIR/<stem>.json when done, DIR/<stem>.work/ while it runs."""
    return f"{entry.name}_{beta:g}"


def bridge_geometry(dim: int, gap_dx: int) -> str:
    """The ``geometry`` a measured point records (and ``--merge`` checks against its set's gap at β)."""
    return f"{dim}D plate bridge, gap {gap_dx} dx"


SAMPLE_TCAP = 0.25  # θ sampled every this many capillary times
CHECKPOINT_SAMPLES = 2  # with a work folder: a checkpoint every this many samples (0.5 t_cap)


def equilibrium_angle(profile: str, beta: float, t_caps: float = T_CAPS, gap_dx: int = GAP_DX,
                      wall_pressure: str = "solved", dim: int = 2, work_dir: str | None = None) -> dict:
    """θ of a plate bridge (``scenarios.plate_bridge``; in 3D periodic along z, straight contact lines) at β, in the
    Taichi runtime already initialised (``_angle``: CPU, f64, one thread).

    With ``work_dir`` the run keeps its checkpoint and θ history there every ``CHECKPOINT_SAMPLES`` samples
    (``taichi_isph.resume.WorkFolder``) and resumes from them if they exist: a 3D point of 2–3 h of CPU can span
    sessions or cluster jobs. The resumed run is the uninterrupted one. A work folder of another run (profile, β,
    duration, gap, wall pressure, dim) is refused."""
    from taichi_isph import observers, scenarios
    from taichi_isph.resume import WorkFolder

    young = math.degrees(math.acos(max(-1.0, min(1.0, 2 * beta - 1))))
    run = {"profile": profile, "beta": beta, "t_caps": t_caps, "gap_dx": gap_dx, "wall_pressure": wall_pressure,
           "dim": dim}
    work = WorkFolder(work_dir, run, CHECKPOINT_SAMPLES)
    # theta_deg is not used (adhesion_ratio = β sets the wall); it only has to be a valid angle
    sim = work.start(lambda: (scenarios.plate_bridge(90.0, gap_dx=gap_dx, profile=profile, adhesion_ratio=beta,
                                                     mu=MU, wall_pressure=wall_pressure, dim=dim)[0], {}))
    dx = sim.params.dx
    plates = scenarios.plate_bridge_plates(gap_dx, dx)
    tc = scenarios.capillary_time(1000.0, 0.072, 0.5 * gap_dx * dx)

    def sample(s):
        left, right = observers.contact_angle_bridge(s.liquid_positions(), plates, dx)
        # one line per sample, so that a long point's log (a cluster job's) shows where it is
        print(f"{dim}D beta={beta:g}: {s.t / tc:.2f} / {t_caps:g} t_cap, theta {left:.1f} / {right:.1f} deg, "
              f"{s.steps} steps, {work.wall_time_s:.0f} s", file=sys.stderr, flush=True)
        return {"left": left, "right": right}

    sim.run(t_caps * tc, [work.observer(SAMPLE_TCAP * tc, sample)], progress=False)
    t = np.array(work.times)
    last = np.column_stack([work.series["left"], work.series["right"]])[t >= (2.0 / 3.0) * t[-1]].ravel()
    return {"beta": beta, "theta_young": young, "theta_measured": float(last.mean()), "theta_std": float(last.std()),
            "lifted_off": False, "steps": sim.steps, "geometry": bridge_geometry(dim, gap_dx),
            "wall_time_s": work.wall_time_s}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--betas", nargs="*", type=float, default=None, help="measure only these β (merged)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (one Taichi runtime each)")
    ap.add_argument("--merge", nargs="+", default=None, metavar="POINT.json",
                    help="store points measured elsewhere (equilibrium_angle's dicts, e.g. one cluster job per β) "
                         "into the one set named by --only, instead of measuring")
    ap.add_argument("--out", default=None, metavar="DIR",
                    help="write each measured point to DIR/<set>_<beta>.json instead of the table (for --merge); "
                         "each point checkpoints to DIR/<set>_<beta>.work/ and the same command resumes it")
    args = ap.parse_args(argv)
    from taichi_isph.io import atomic_write_json

    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
    sets = [s for s in SETS if not args.only or s.name in args.only]
    if args.merge:
        if len(sets) != 1:
            print(f"--merge needs --only with one of {[s.name for s in SETS]}, got {args.only}", file=sys.stderr)
            return 2
        (entry,) = sets
        points = [json.loads(Path(f).read_text()) for f in args.merge]
        for pt in points:
            want = bridge_geometry(entry.dim, entry.gap(pt["beta"]))
            if pt.get("geometry") != want:
                print(f"{pt.get('geometry')!r} at beta={pt['beta']} does not belong to set {entry.name}: "
                      f"allowed {want!r}", file=sys.stderr)
                return 2
        store(entry, points, partial=True)
        return 0
    for entry in sets:
        runs = [(entry.profile, b, T_CAPS, entry.gap(b), entry.wall_pressure, entry.dim,
                 str(Path(args.out) / f"{point_stem(entry, b)}.work") if args.out else None)
                for b in (args.betas or entry.betas)]
        points = []
        # one job runs in this process (a cluster job per β); each point is stored as it ends, so a killed
        # calibration keeps the points it finished
        pool = multiprocessing.get_context("spawn").Pool(args.jobs) if args.jobs > 1 else None
        with pool or contextlib.nullcontext():
            for pt in (pool.imap_unordered(_angle, runs) if pool else map(_angle, runs)):
                print(json.dumps({"set": entry.name, **pt}), flush=True)
                points.append(pt)
                if args.out:
                    atomic_write_json(Path(args.out) / f"{point_stem(entry, pt['beta'])}.json", pt)
                else:
                    store(entry, points, partial=bool(args.betas))
    return 0


def store(entry: WettingSet, points: list[dict], partial: bool) -> None:
    """Write a set's measured ``points`` into calibration.json (atomically), merged as ``merge_points`` says."""
    from taichi_isph.calibration import TABLE
    from taichi_isph.io import atomic_write_json

    table = json.loads(TABLE.read_text()) if TABLE.exists() else {"entries": []}
    table.setdefault("wetting", [])
    old = next((e["points"] for e in table["wetting"] if e["name"] == entry.name), [])
    table["wetting"] = [e for e in table["wetting"] if e["name"] != entry.name] + [{
        "name": entry.name, "profile": entry.profile, "dim": entry.dim, "rc_over_dx": entry.rc_over_dx,
        "h_over_dx": entry.h_over_dx, "wall_pressure": entry.wall_pressure,
        "points": merge_points(old, points, partial),
        "command": f"python tools/calibrate_wetting.py --only {entry.name}",
        "date": datetime.date.today().isoformat()}]
    atomic_write_json(TABLE, table)


def merge_points(old: list[dict], new: list[dict], partial: bool) -> list[dict]:
    """A set's points after ``new`` were measured, by descending β: a partial run (``--betas``) replaces only the
    points at its β values and keeps the rest; a full run replaces them all."""
    done = {p["beta"] for p in new}
    kept = [p for p in old if p["beta"] not in done] if partial else []
    return sorted(kept + list(new), key=lambda p: -p["beta"])


def _angle(run: tuple) -> dict:
    """One point in its own Taichi runtime (a pool worker, or this process with --jobs 1): CPU, f64, one thread."""
    from taichi_isph import runtime as rt

    rt.init("cpu", "f64", threads=1)
    return equilibrium_angle(*run)


if __name__ == "__main__":
    sys.exit(main())
