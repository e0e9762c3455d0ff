"""The size dependence of the sessile contact angle, read two ways, and the plate bridge each reading predicts.

Reads the ``run_result.json`` files of ``contact_angle`` runs below the given folders (a sweep over ``radius_dx``,
e.g. ``--emit-plan`` lines run by ``validation.run_one --results-dir DIR``), groups them by (dimension, profile,
θ0, wetting, wall pressure, start, adhesion ratio) and fits each group with ≥ 2 radii, for the circle/sphere-fit and
the cap angle (a = the drop's base half-width, in dx):

- **liquid pressure** (2D and 3D; ``observers.pressure_angle_fit``): cos θ = cos θ_p0 + k p, p/σ = (d − 1) sin θ / a
  the drop's Laplace pressure (``observers.cap_laplace_pressure``). With the wetting map's walls (``wetting`` =
  calibrated) it also prints the angle this line predicts for the map's own plate bridge (p/σ = −2 cos θ / gap,
  the gap read from ``calibration.json``; ``observers.plate_bridge_angle``), which by the map's construction reads
  θ0: drops and bridge on one line would mean the size dependence is the pressure's (it predicted the 3D map's
  20 dx bridges within 2–3°, but not a 30 dx bridge: docs/measurements.md, "The wetting angle's finite-size
  dependence");
- **line tension** (3D only; a 2D contact line is a point; ``observers.modified_young_fit``): cos θ = cos θ∞ −
  τ/(σ a), whose straight-lined bridge would read θ∞.

    python -m validation contact_angle --tier paper --sweep radius_dx=10,14,20 --emit-plan plan.jsonl
    (one `python -m validation.run_one - --threads 1 --results-dir runs/` per line)
    .venv/bin/python tools/drop_size.py runs/ [--json out.json]
"""

import argparse
import json
import math
import re
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from taichi_isph.calibration import TABLE  # noqa: E402
from taichi_isph.io import atomic_write_json  # noqa: E402
from taichi_isph.observers import cap_laplace_pressure, modified_young_fit, plate_bridge_angle, pressure_angle_fit  # noqa: E402

GROUP_KEYS = ("dim", "profile", "theta0", "wetting", "wall_pressure", "start", "adhesion_ratio")


def load_runs(folders) -> list[dict]:
    """Every finished contact_angle run below ``folders``: its parameters and measured angles."""
    runs = []
    for folder in folders:
        for path in sorted(Path(folder).rglob("run_result.json")):
            d = json.loads(path.read_text())
            if d.get("run", {}).get("case") != "contact_angle" or not d.get("ok"):
                continue
            p, m = d["params"], d["measured"]
            runs.append({**{k: p.get(k) for k in GROUP_KEYS}, "radius_dx": p["radius_dx"], "dx": p["dx"],
                         "a_um": m["base_half_width_um"], "fit": m["theta_fit"], "cap": m["theta_cap"],
                         "drift": m["theta_fit_drift"]})
    return runs


def map_gaps(table=None) -> dict:
    """(dim, profile, wall_pressure) → [(θ [deg], gap [dx])] of the plate bridges its wetting map was measured on."""
    table = table if table is not None else json.loads(TABLE.read_text())
    gaps = {}
    for entry in table.get("wetting", []):
        points = [(pt.get("theta_measured"), int(m.group(1))) for pt in entry["points"]
                  if (m := re.search(r"gap (\d+) dx", pt.get("geometry", "")))]
        if points:
            gaps[(entry["dim"], entry["profile"], entry.get("wall_pressure", "solved"))] = points
    return gaps


def bridge_gap(points, theta0: float) -> int:
    """The gap [dx] of the map's bridges at θ0: that of its point nearest θ0 in cos θ (the 3D map's gap depends on β:
    tools/calibrate_wetting.gap_3d)."""
    if len({g for _, g in points}) == 1:
        return points[0][1]
    return min(points, key=lambda p: abs(math.cos(math.radians(p[0])) - math.cos(math.radians(theta0))))[1]


def fit_groups(runs, gaps=None) -> list[dict]:
    gaps = map_gaps() if gaps is None else gaps
    groups = defaultdict(list)
    for r in runs:
        groups[tuple(r[k] for k in GROUP_KEYS)].append(r)
    rows = []
    for key, members in sorted(groups.items(), key=lambda kv: tuple(
            (0, v, "") if isinstance(v, (int, float)) else (1, 0, str(v)) for v in kv[0])):
        members.sort(key=lambda r: r["radius_dx"])
        row = {**dict(zip(GROUP_KEYS, key, strict=True)), "radius_dx": [r["radius_dx"] for r in members],
               "a_um": [r["a_um"] for r in members], "fit_deg": [r["fit"] for r in members],
               "cap_deg": [r["cap"] for r in members], "drift_deg": [r["drift"] for r in members]}
        if len({r["a_um"] for r in members}) < 2:
            rows.append(row)
            continue
        dx_um = 1e6 * members[0]["dx"]
        a_dx = [a / dx_um for a in row["a_um"]]
        points = gaps.get((row["dim"], row["profile"], row["wall_pressure"] or "solved"))
        if row["wetting"] == "calibrated" and points:
            gap = row["bridge_gap_dx"] = bridge_gap(points, row["theta0"])
        for angle in ("fit", "cap"):
            theta = row[f"{angle}_deg"]
            pf = pressure_angle_fit(cap_laplace_pressure(a_dx, theta, row["dim"]), theta)
            fits = {"pressure": {"theta_p0_deg": pf["theta_p0_deg"], "slope_dx": pf["slope"],
                                 "rms_residual_deg": pf["rms_residual_deg"]}}
            if "bridge_gap_dx" in row:
                fits["pressure"]["bridge_deg"] = plate_bridge_angle(pf["theta_p0_deg"], pf["slope"], gap)
            if row["dim"] == 3:
                f = modified_young_fit(a_dx, theta)
                fits["line_tension"] = {"theta_inf_deg": f["theta_inf_deg"], "tau_over_sigma_dx": f["tau_over_sigma"],
                                        "rms_residual_deg": f["rms_residual_deg"]}
            row[angle] = fits
        rows.append(row)
    return rows


def _pair(r, model, key, fmt):
    if "fit" not in r or model not in r["fit"] or key not in r["fit"][model]:
        return "–"
    return f"{format(r['fit'][model][key], fmt)} / {format(r['cap'][model][key], fmt)}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", help="folders searched for run_result.json")
    ap.add_argument("--json", default=None, help="write the rows here (atomically)")
    args = ap.parse_args(argv)
    rows = fit_groups(load_runs(args.folders))
    if not rows:
        print(f"no finished contact_angle run below {args.folders}", file=sys.stderr)
        return 2
    print("fit / cap angles; pressure line cos θ = cos θ_p0 + k p (p/σ = (d−1) sin θ / a, k in dx), its plate bridge "
          "(map's gap; the map reads θ0 there); 3D line tension cos θ = cos θ∞ − τ/(σ a)")
    print("| dim | profile | θ0 | R0 [dx] | a [μm] | fit / cap [deg] | θ_p0 | k [dx] | rms | bridge (gap) "
          "| θ∞ | τ/σ [dx] | rms |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        pairs = " · ".join(f"{f:.1f} / {c:.1f}" for f, c in zip(r["fit_deg"], r["cap_deg"], strict=True))
        bridge = _pair(r, "pressure", "bridge_deg", ".1f")
        if bridge != "–":
            bridge += f" ({r['bridge_gap_dx']} dx)"
        print(f"| {r['dim']} | {r['profile']} | {r['theta0']:g} | {', '.join(f'{x:g}' for x in r['radius_dx'])} | "
              f"{', '.join(f'{x:.0f}' for x in r['a_um'])} | {pairs} | {_pair(r, 'pressure', 'theta_p0_deg', '.1f')} "
              f"| {_pair(r, 'pressure', 'slope_dx', '+.2f')} | {_pair(r, 'pressure', 'rms_residual_deg', '.2f')} "
              f"| {bridge} | {_pair(r, 'line_tension', 'theta_inf_deg', '.1f')} "
              f"| {_pair(r, 'line_tension', 'tau_over_sigma_dx', '+.2f')} "
              f"| {_pair(r, 'line_tension', 'rms_residual_deg', '.2f')} |")
    if args.json:
        atomic_write_json(args.json, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
