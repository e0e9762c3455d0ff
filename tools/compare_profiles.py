"""Pairwise-force profiles compared (2D, R = 20 dx): does the particle liquid flow, and are σ and θ right?

    python tools/compare_profiles.py [--profiles smooth cosine] [--quick]

For each profile at its recommended (r_c, h): the affine lattice shear modulus in units of σ/R
(tools/shear_modulus.py), an ε = 0.1 elliptic drop (sign changes of the deformation, period against
Rayleigh), square-drop roundness, the Laplace-fit σ on three radii, sessile drops at 30° and 150°
(circle-fit angle; is the contact line moving?) and the cost per step. Prints a table and writes
results/_sections/profiles.json, which the report shows as its own section.
"""

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from taichi_isph import runtime  # noqa: E402

RHO, SIGMA, R_DX = 1000.0, 0.072, 20


def ellipse(profile, t_caps):
    from taichi_isph import observers, scenarios
    from taichi_isph.simulation import Observer

    sim = scenarios.free_drop(2, radius_dx=R_DX, shape="ellipse", eps=0.1, mu=1e-3, profile=profile)
    dx = sim.params.dx
    tc = scenarios.capillary_time(RHO, SIGMA, R_DX * dx)
    ts, ds = [], []
    sim.run(t_caps * tc, [Observer(0.02 * tc, lambda s: (ts.append(s.t), ds.append(observers.deformation(
        s.liquid_positions()))))], progress=False)
    ds = np.array(ds)
    period = observers.oscillation_period(ts, ds)
    return {"sign_changes": int(len(observers.zero_crossings(ts, ds))),
            "period_over_rayleigh": period / scenarios.rayleigh_period(2, RHO, SIGMA, R_DX * dx),
            "min_deformation": float(ds.min()), "initial_deformation": float(ds[0]),
            "ms_per_step": 1e3 * sim.wall_time / max(sim.steps, 1), "steps": sim.steps}


def square(profile, t_caps):
    from taichi_isph import observers, scenarios

    sim = scenarios.free_drop(2, radius_dx=R_DX, shape="square", mu=0.02, profile=profile)
    sim.run(t_caps * scenarios.capillary_time(RHO, SIGMA, R_DX * sim.params.dx), progress=False)
    mean, std = observers.surface_radius_stats(sim.liquid_positions(), sim.params.dx)
    return {"roundness_std_over_mean": std / mean}


def laplace(profile, rc, h, radii):
    from taichi_isph import calibration, capillary

    kappa = capillary.calibration_factor(profile, 2, rc, h)
    res = calibration.measure_sigma(2, profile, rc, h, radii, kappa=kappa)
    return {"sigma_error": res["sigma_ratio"] - 1.0, "laplace_rms_pa": res["rms_residual_pa"], "kappa": kappa}


def sessile(profile, theta, t_caps):
    from taichi_isph import observers, scenarios
    from taichi_isph.simulation import Observer

    start = 90.0 if theta <= 90 else theta
    sim, level = scenarios.sessile_drop(theta, radius_dx=R_DX, start_theta_deg=start, mu=0.005, profile=profile)
    dx = sim.params.dx
    tc = scenarios.capillary_time(RHO, SIGMA, R_DX * dx)
    hist = []
    sim.run(t_caps * tc, [Observer(0.1 * tc, lambda s: hist.append(
        (s.t / tc, observers.contact_angle_circle(s.liquid_positions(), level, dx),
         observers.contact_angle_cap(s.liquid_positions(), level, dx)["base_half_width"] / dx)))], progress=False)
    h = np.array(hist)
    last = h[h[:, 0] >= 0.75 * h[-1, 0]]
    return {"theta_fit": float(last[:, 1].mean()), "theta_fit_std": float(last[:, 1].std()),
            "base_travel_dx": float(np.ptp(h[:, 2])), "lifted_off": bool(sim.liquid_positions()[:, 1].min() > 2 * dx)}


def run_profile(name, quick):
    from shear_modulus import shear_modulus

    from taichi_isph.capillary import get_profile

    prof = get_profile(name)
    rc, h = prof.recommended_rc_over_dx, prof.recommended_h_over_dx
    t0 = time.perf_counter()
    g = shear_modulus(name, 2, rc, h, R_over_dx=R_DX)
    kappa_txt = "measured"
    row = {"profile": name, "rc_over_dx": rc, "h_over_dx": h,
           "shear_modulus_over_capillary": g.get("G_total_over_capillary", g.get("G_over_sigma_R", float("nan")))}
    row.update(ellipse(name, 2.0 if quick else 5.0))
    row.update(square(name, 1.0 if quick else 3.0))
    row.update(laplace(name, rc, h, (21, 24) if quick else (21, 24, 28)))
    for th in (30.0, 150.0):
        s = sessile(name, th, 1.0 if quick else 5.0)
        row.update({f"sessile{int(th)}_{k}": v for k, v in s.items()})
    row["wall_time_s"] = time.perf_counter() - t0
    row["kappa_source"] = kappa_txt
    return row


COLUMNS = [("profile", "profile", "{}"), ("rc_over_dx", "r_c/dx", "{:.0f}"), ("h_over_dx", "h/dx", "{:.1f}"),
           ("shear_modulus_over_capillary", "G/(σ/R)", "{:.2f}"), ("sign_changes", "ellipse sign changes", "{}"),
           ("period_over_rayleigh", "period/Rayleigh", "{:.2f}"),
           ("roundness_std_over_mean", "square std/mean", "{:.4f}"), ("sigma_error", "σ error", "{:+.3f}"),
           ("laplace_rms_pa", "Laplace rms [Pa]", "{:.1f}"), ("sessile30_theta_fit", "θ(30°)", "{:.1f}"),
           ("sessile30_base_travel_dx", "30° base travel [dx]", "{:.1f}"),
           ("sessile150_theta_fit", "θ(150°)", "{:.1f}"), ("sessile150_lifted_off", "150° lifted off", "{}"),
           ("ms_per_step", "ms/step", "{:.1f}")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profiles", nargs="*", default=["smooth", "cosine"])
    ap.add_argument("--quick", action="store_true", help="short runs (a check that it works, not the table)")
    ap.add_argument("--out", default=str(ROOT / "results" / "_sections" / "profiles.json"))
    args = ap.parse_args(argv)
    runtime.init("cpu", "f64")
    from taichi_isph.io import atomic_write_json

    rows = [run_profile(p, args.quick) for p in args.profiles]
    header = [c[1] for c in COLUMNS]
    table = [[c[2].format(r[c[0]]) if not (isinstance(r[c[0]], float) and math.isnan(r[c[0]])) else "nan"
              for c in COLUMNS] for r in rows]
    widths = [max(len(h), *(len(t[i]) for t in table)) for i, h in enumerate(header)]
    print("  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True)))
    for t in table:
        print("  ".join(v.rjust(w) for v, w in zip(t, widths, strict=True)))
    atomic_write_json(args.out, {
        "title": "Pairwise-force profiles compared (2D, R = 20 dx)",
        "text": ("Command: python tools/compare_profiles.py. Ellipse ε = 0.1, water (Oh ≈ 0.008), 5 capillary "
                 "times; square of side 40 dx at μ = 0.02 Pa s after 3 capillary times; σ from the Laplace slope "
                 "on R = 21, 24, 28 dx with the measured κ (smaller drops: see validation/laplace.py); "
                 "sessile drops at μ = 0.005 Pa s after 5 capillary "
                 "times (θ: circle fit, mean over the last quarter). G: affine lattice shear modulus "
                 "(tools/shear_modulus.py) over σ/R." + (" QUICK RUN: not the table." if args.quick else "")),
        "table": {"columns": header, "rows": table}, "raw": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
