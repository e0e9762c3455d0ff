"""Measure σ_eff/σ_mf (κ) from the Laplace slope of static drops (and bubbles) and store it in calibration.json.

The slope p(1/R) is linear only once the drop is several interface thicknesses wide: in 2D (smooth, r_c = 6 dx) the
centre pressures at R = 20, 25, 30 dx lie on one line to 0.02 Pa, while R·(p_c − P0) is 0.98 σ at R = 15 dx and 0.89
σ at R = 10 dx (an interface r_c thick on a drop 1.7 r_c wide). So κ is measured on radii ≥ 3 r_c: 2D R = 20–30 dx.
In 2D the fit runs over drops *and* bubbles of those radii (the curvature of both signs, since 2026-12-23): the
convex drops alone read 3 % below the planar interface's σ and the concave bubbles 0.4 % above it (a correction odd
in the curvature; docs/measurements.md, "Drops, bubbles and the flat interface"), which the two signs cancel. The
smooth well's 3D set likewise since 2026-12-24 (the cosine's keeps its spheres), on liquid cylinders and cylindrical
voids periodic along their axis (Δp = σ/R; a 3D box around a spherical bubble of R = 20 dx holds ≈ 8.5·10⁵
particles, a 14 dx long cylindrical void's ≈ 6·10⁴): the spherical drops alone, the 3D calibration from 2026-12-21
to then (whose slope is flat from 3 r_c on: 0.38 / 0.50 / 0.55 / 0.55 of the old 3D value over R = 14–16 / 16–18 /
18–22 / 22–26 dx), left the flat slab's σ 3.2 % high. Each set fitted over both signs also stores the planar σ
measured mechanically on a flat slab (calibration.planar_sigma, Kirkwood–Buff) at the same mean-field strengths, as
``kappa_planar_kb``: an independent check of κ. 3D runs settle within 0.25 t_cap (the centre pressure of a drop of R
= 14 dx constant to 1 Pa from there on; R = 18 dx reads the same to 0.02 % after 0.4 + 0.2 t_cap as after 2 + 1), so
the 3D sets run that shorter protocol. The case validation/laplace.py verifies κ on other radii and reports the
small-drop deviation. The runs of a set go to ``--jobs`` worker processes (one Taichi runtime each, ``--threads``
threads).

    python tools/calibrate_sigma.py [--only smooth-2d ...] [--jobs 2]

Each entry records the radii, the pressures, the fit and this command, so that it can be
reproduced. The engine then sets s_ll = σ / (κ σ_mf per unit s) (capillary.PairStrengths).
"""

import argparse
import datetime
import json
import multiprocessing
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

# (name, dim, profile, rc/dx, h/dx, calibration radii in dx (>= 3 r_c), relaxation and sampling [t_cap], shapes)
SETS = [
    ("smooth-2d", 2, "smooth", 6.0, 2.0, (20, 25, 30), 2.0, 1.0, ("drop", "bubble")),
    ("cosine-2d", 2, "cosine", 4.0, 1.5, (20, 25, 30), 2.0, 1.0, ("drop", "bubble")),
    ("smooth-3d", 3, "smooth", 6.0, 2.0, (18, 22, 26), 0.4, 0.2, ("cylinder", "cylinder_bubble")),
    ("cosine-3d", 3, "cosine", 4.0, 1.5, (12, 15, 18), 0.4, 0.2, ("drop",)),
]
DX = 1e-5  # the calibration's spacing (measure_sigma's default)
# the planar check's slab: periodic width and thickness [dx]; 2D σ the same to 1e-5 at 120 × 60, 3D to 1e-4 at 30² × 40
SLAB_DX = {2: (76, 40), 3: (24, 36)}


def _job(arch: str, threads: int, shape: str, dim: int, radius_dx: float, relax: float, average: float, kw: dict):
    """One run in a worker process (its own Taichi runtime): a Laplace shape, or the flat slab."""
    from taichi_isph import calibration, runtime

    runtime.init(arch, "f64", threads=threads)
    if shape == "slab":
        width, thickness = SLAB_DX[dim]
        sp = calibration.slab_params(dim, width * DX, thickness * DX, DX, **kw)
        return {"shape": "slab", **calibration.planar_sigma(sp, thickness * DX, relax, average)}
    return {"shape": shape, **calibration.static_pressure(shape, dim, radius_dx * DX, DX, relax, average, **kw)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help=f"subset of {[s[0] for s in SETS]}")
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes, one Taichi runtime each (default 2)")
    ap.add_argument("--threads", type=int, default=1, help="CPU threads per worker (default 1)")
    ap.add_argument("--dry-run", action="store_true", help="print the entries, do not write calibration.json")
    args = ap.parse_args(argv)
    from taichi_isph.calibration import TABLE, curvature_sign, drop_params, fit_runs
    from taichi_isph.io import atomic_write_json

    table = json.loads(TABLE.read_text()) if TABLE.exists() else {"entries": []}
    for name, dim, profile, rc, h, radii, relax, average, shapes in SETS:
        if args.only and name not in args.only:
            continue
        kw = dict(profile=profile, rc_over_dx=rc, h_over_dx=h, kappa=1.0)
        jobs = [(shape, r) for shape in shapes for r in radii]
        both_signs = any(curvature_sign(shape) < 0 for shape in shapes)
        if both_signs:  # a set fitted over both signs of the curvature is checked on the flat slab
            jobs.append(("slab", 0))
        # the costliest first: the voids (their periodic boxes), then the larger radii
        jobs.sort(key=lambda j: (j[0] != "slab" and curvature_sign(j[0]) < 0, j[1]), reverse=True)
        with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
            out = pool.starmap(_job, [(args.arch, args.threads, shape, dim, r, relax, average, kw)
                                      for shape, r in jobs])
        runs = sorted((o for o in out if o["shape"] != "slab"), key=lambda o: (shapes.index(o["shape"]), o["radius"]))
        res = fit_runs(runs, dim, drop_params(dim, DX, DX, **kw).sigma)
        entry = {"name": name, "profile": profile, "dim": dim, "rc_over_dx": rc, "h_over_dx": h,
                 "kappa": res["sigma_ratio"], "P0_pa": res["P0"], "rms_residual_pa": res["rms_residual_pa"],
                 "shapes": [r["shape"] for r in runs],
                 "radii_over_dx": [round(r["radius"] / DX, 6) for r in runs],
                 "p_centre_pa": [r["p_centre"] for r in runs],
                 "relax_tcap": relax, "average_tcap": average,
                 "command": f"python tools/calibrate_sigma.py --only {name}",
                 "date": datetime.date.today().isoformat()}
        if both_signs:
            slab = next(o for o in out if o["shape"] == "slab")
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
