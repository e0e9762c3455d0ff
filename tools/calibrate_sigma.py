"""Measure σ_eff/σ_mf (κ) from the Laplace slope of static drops (and bubbles) and store it in calibration.json.

The slope p(1/R) is linear only once the drop is several interface thicknesses wide: in 2D (smooth,
r_c = 6 dx) the centre pressures at R = 20, 25, 30 dx lie on one line to 0.02 Pa, while R·(p_c − P0)
is 0.98 σ at R = 15 dx and 0.89 σ at R = 10 dx (an interface r_c thick on a drop 1.7 r_c wide). So κ is
measured on radii ≥ 3 r_c: 2D R = 20–30 dx. In 2D the fit runs over drops *and* bubbles of those radii (the
curvature of both signs, since 2026-12-23): the convex drops alone read 3 % below the planar interface's σ
and the concave bubbles 0.4 % above it (a correction odd in the curvature; docs/measurements.md, "Drops,
bubbles and the flat interface"), which the two signs cancel. Each 2D entry also stores the planar σ measured
mechanically on a flat slab (calibration.planar_sigma, Kirkwood–Buff) at the same mean-field strengths, as
``kappa_planar_kb``: an independent check of κ. 3D likewise from drops alone (since 2026-12-21): the local
slope between neighbouring radii is 0.38 / 0.50 / 0.55 / 0.55 of the old 3D value over R = 14–16 / 16–18 /
18–22 / 22–26 dx, i.e. flat from 3 r_c on, while the 3D κ measured on R = 7–11 dx before (0.925) made large
drops' σ 0.55 of the target (docs/measurements.md, "The 3D σ calibration"). 3D drops settle within 0.25 t_cap
(the centre pressure of R = 14 dx constant to 1 Pa from there on; R = 18 dx reads the same to 0.02 % after
0.4 + 0.2 t_cap as after 2 + 1), so the 3D sets run that shorter protocol. The case validation/laplace.py
verifies κ on other radii and reports the small-drop deviation.

    python tools/calibrate_sigma.py [--only smooth-2d ...]

Each entry records the radii, the pressures, the fit and this command, so that it can be
reproduced. The engine then sets s_ll = σ / (κ σ_mf per unit s) (capillary.PairStrengths).
"""

import argparse
import datetime
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from taichi_isph import runtime  # noqa: E402

# (name, dim, profile, rc/dx, h/dx, calibration radii in dx (>= 3 r_c), relaxation and sampling [t_cap], shapes)
SETS = [
    ("smooth-2d", 2, "smooth", 6.0, 2.0, (20, 25, 30), 2.0, 1.0, ("drop", "bubble")),
    ("cosine-2d", 2, "cosine", 4.0, 1.5, (20, 25, 30), 2.0, 1.0, ("drop", "bubble")),
    ("smooth-3d", 3, "smooth", 6.0, 2.0, (18, 22, 26), 0.4, 0.2, ("drop",)),
    ("cosine-3d", 3, "cosine", 4.0, 1.5, (12, 15, 18), 0.4, 0.2, ("drop",)),
]
DX = 1e-5  # the calibration's spacing (measure_sigma's default)
SLAB_DX = (76, 40)  # the planar check's slab in 2D: periodic width and thickness [dx] (σ the same to 1e-5 at 120 × 60)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help=f"subset of {[s[0] for s in SETS]}")
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--threads", type=int, default=None, help="CPU threads (default: all)")
    ap.add_argument("--dry-run", action="store_true", help="print the entries, do not write calibration.json")
    args = ap.parse_args(argv)
    runtime.init(args.arch, "f64", threads=args.threads)
    from taichi_isph.calibration import TABLE, measure_sigma, planar_sigma, slab_params
    from taichi_isph.io import atomic_write_json

    table = json.loads(TABLE.read_text()) if TABLE.exists() else {"entries": []}
    for name, dim, profile, rc, h, radii, relax, average, shapes in SETS:
        if args.only and name not in args.only:
            continue
        res = measure_sigma(dim, profile, rc, h, radii, dx=DX, relax_tcap=relax, average_tcap=average, shapes=shapes)
        entry = {"name": name, "profile": profile, "dim": dim, "rc_over_dx": rc, "h_over_dx": h,
                 "kappa": res["sigma_ratio"], "P0_pa": res["P0"], "rms_residual_pa": res["rms_residual_pa"],
                 "shapes": [r["shape"] for r in res["runs"]],
                 "radii_over_dx": [round(r["radius"] / DX, 6) for r in res["runs"]],
                 "p_centre_pa": [r["p_centre"] for r in res["runs"]],
                 "relax_tcap": relax, "average_tcap": average,
                 "command": f"python tools/calibrate_sigma.py --only {name}",
                 "date": datetime.date.today().isoformat()}
        if dim == 2:
            slab = planar_sigma(slab_params(dim, SLAB_DX[0] * DX, SLAB_DX[1] * DX, DX, profile=profile,
                                            rc_over_dx=rc, h_over_dx=h, kappa=1.0), SLAB_DX[1] * DX)
            entry["kappa_planar_kb"] = slab["sigma"] / res["sigma_in"]
            entry["P0_planar_pa"] = slab["p_bulk"]
        print(json.dumps(entry), flush=True)
        if args.dry_run:
            continue
        table["entries"] = [e for e in table["entries"] if e["name"] != name] + [entry]
        atomic_write_json(TABLE, table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
