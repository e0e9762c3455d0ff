"""The size dependence of the 3D contact angle: θ∞ and the line tension τ/σ from drops of several radii.

Reads the ``run_result.json`` files of ``contact_angle`` runs below the given folders (a sweep over ``radius_dx``,
e.g. ``--emit-plan`` lines run by ``validation.run_one --results-dir DIR``), groups them by (dimension, profile,
θ0, wetting, wall pressure, start, adhesion ratio) and fits each group with ≥ 2 radii by the modified Young equation
cos θ(a) = cos θ∞ − τ/(σ a) (``observers.modified_young_fit``; a = the drop's base half-width), for the sphere-fit
and the cap angle. 2D runs are listed but not fitted (a 2D contact line is a point: no line tension).

    python -m validation contact_angle --tier paper --sweep radius_dx=10,14,20 --emit-plan plan.jsonl
    (one `python -m validation.run_one - --threads 1 --results-dir runs/` per line)
    .venv/bin/python tools/line_tension.py runs/ [--json out.json]
"""

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from taichi_isph.io import atomic_write_json  # noqa: E402
from taichi_isph.observers import modified_young_fit  # noqa: E402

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


def fit_groups(runs) -> list[dict]:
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
        radii = {r["a_um"] for r in members}
        if key[0] == 3 and len(radii) >= 2:
            dx_um = 1e6 * members[0]["dx"]
            for angle in ("fit", "cap"):
                f = modified_young_fit(row["a_um"], row[f"{angle}_deg"])
                row[angle] = {"theta_inf_deg": f["theta_inf_deg"], "tau_over_sigma_dx": f["tau_over_sigma"] / dx_um,
                              "rms_residual_deg": f["rms_residual_deg"]}
        rows.append(row)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", help="folders searched for run_result.json")
    ap.add_argument("--json", default=None, help="write the rows here (atomically)")
    args = ap.parse_args(argv)
    rows = fit_groups(load_runs(args.folders))
    if not rows:
        print(f"no finished contact_angle run below {args.folders}", file=sys.stderr)
        return 2
    print("| dim | profile | θ0 | R0 [dx] | a [μm] | fit / cap [deg] | θ∞ fit / cap | τ/σ fit / cap [dx] "
          "| rms fit / cap |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        pairs = " · ".join(f"{f:.1f} / {c:.1f}" for f, c in zip(r["fit_deg"], r["cap_deg"], strict=True))
        fitted = "fit" in r
        inf = f"{r['fit']['theta_inf_deg']:.1f} / {r['cap']['theta_inf_deg']:.1f}" if fitted else "–"
        tau = f"{r['fit']['tau_over_sigma_dx']:+.2f} / {r['cap']['tau_over_sigma_dx']:+.2f}" if fitted else "–"
        rms = f"{r['fit']['rms_residual_deg']:.2f} / {r['cap']['rms_residual_deg']:.2f}" if fitted else "–"
        print(f"| {r['dim']} | {r['profile']} | {r['theta0']:g} | {', '.join(f'{x:g}' for x in r['radius_dx'])} | "
              f"{', '.join(f'{x:.0f}' for x in r['a_um'])} | {pairs} | {inf} | {tau} | {rms} |")
    if args.json:
        atomic_write_json(args.json, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
