"""Measure the equilibrium contact angle θ(β) against the adhesion ratio β = s_sl/s_ll, and store it.

    python tools/calibrate_wetting.py [--only smooth-2d ...]

Why (physics.md §11): Young's relation s_sl = s_ll (1 + cos θ)/2 (paper eq. 6) assumes that cohesion
and adhesion scale alike with s. In ISPH the bulk pressure also acts between liquid and wall particles
(extrapolated wall pressure), and that part does not scale with β, so hydrophilic angles come out too
large (measured: nominal 30° reads ≈ 48°, 60° ≈ 67°, 90° ≈ 92°). As for σ, the map is *measured*: sessile drops (2D,
R = 20 dx, μ = 0.005 Pa s, 5 capillary times, circle-fit angle averaged over the last quarter) at
fixed β values, none of them the validation angles; capillary.wetting_ratio() inverts it by
monotone interpolation in cos θ. Each entry records its command.
"""

import argparse
import datetime
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from taichi_isph import runtime  # noqa: E402

BETAS = (1.3, 1.15, 1.0, 0.97, 0.93, 0.85, 0.7, 0.5, 0.3, 0.15, 0.05)
# Only the engine default is calibrated: the paper's cosine profile runs with Young's eq. 6, as in the
# paper (its measured θ(β), pinned, is kept in tools/wetting_cosine_2d.json for the record).
SETS = [("smooth-2d", 2, "smooth", 6.0, 2.0)]


def equilibrium_angle(profile: str, beta: float, t_caps: float = 5.0) -> dict:
    from taichi_isph import observers, scenarios
    from taichi_isph.simulation import Observer

    young = math.degrees(math.acos(max(-1.0, min(1.0, 2 * beta - 1))))
    start = 90.0 if young <= 90.0 else young
    # theta_deg only sizes the periodic substrate here (wide enough for a cap at Young's angle, ≥ 12°);
    # the adhesion is set by adhesion_ratio = β
    sim, level = scenarios.sessile_drop(min(max(young, 12.0), 170.0), radius_dx=20, start_theta_deg=start,
                                        mu=0.005, profile=profile, adhesion_ratio=beta)
    dx = sim.params.dx
    tc = scenarios.capillary_time(1000.0, 0.072, 20 * dx)
    hist = []
    sim.run(t_caps * tc, [Observer(0.1 * tc, lambda s: hist.append(
        (s.t, observers.contact_angle_circle(s.liquid_positions(), level, dx))))], progress=False)
    h = np.array(hist)
    last = h[h[:, 0] >= 0.75 * h[-1, 0], 1]
    return {"beta": beta, "theta_young": young, "theta_measured": float(last.mean()), "theta_std": float(last.std()),
            "lifted_off": bool(sim.liquid_positions()[:, 1].min() > 2 * dx), "steps": sim.steps}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--betas", nargs="*", type=float, default=None, help="measure only these β (merged)")
    args = ap.parse_args(argv)
    runtime.init("cpu", "f64")
    from taichi_isph.calibration import TABLE
    from taichi_isph.io import atomic_write_json

    for name, dim, profile, rc, h in SETS:
        if args.only and name not in args.only:
            continue
        points = []
        for beta in args.betas or BETAS:
            pt = equilibrium_angle(profile, beta)
            print(json.dumps({"set": name, **pt}), flush=True)
            points.append(pt)
        table = json.loads(TABLE.read_text()) if TABLE.exists() else {"entries": []}
        table.setdefault("wetting", [])
        if args.betas:  # merge with the points already measured
            old = next((e["points"] for e in table["wetting"] if e["name"] == name), [])
            points = sorted([p for p in old if p["beta"] not in args.betas] + points, key=lambda p: -p["beta"])
        table["wetting"] = [e for e in table["wetting"] if e["name"] != name] + [{
            "name": name, "profile": profile, "dim": dim, "rc_over_dx": rc, "h_over_dx": h, "points": points,
            "command": f"python tools/calibrate_wetting.py --only {name}", "date": datetime.date.today().isoformat()}]
        atomic_write_json(TABLE, table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
