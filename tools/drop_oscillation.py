"""σ from the mode-2 oscillation of a free drop: the period against Rayleigh's (physics.md §8), an independent,
dynamic check of the static Laplace calibration.

An ellipse (2D) or ellipsoid (3D) of semi-axes R(1+ε), R/(1+ε) is released with no gravity; the deformation
(``observers.deformation``) is sampled every 0.02 t_cap, its zero crossings are interpolated, and the period is twice
their mean spacing. Rayleigh: ω² = 6σ/(ρR³) (2D), 8σ/(ρR³) (3D) for an inviscid drop with a sharp interface, so
σ_eff/σ = (T_Rayleigh/T)². Measured 2026-12-21 (docs/measurements.md, "The 3D σ calibration"): 2D R = 14 / 20 dx
1.21 / 1.045; 3D R = 14 dx 1.13 (0.65 with the 3D κ fitted to R = 7–11 dx before).

    .venv/bin/python tools/drop_oscillation.py --dim 3 --radius-dx 14 [--eps 0.1 --mu 1e-3 --tcap 5 --threads 1]
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from taichi_isph import runtime  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dim", type=int, choices=(2, 3), default=3)
    ap.add_argument("--radius-dx", type=float, default=14.0, help="drop radius R [dx]")
    ap.add_argument("--eps", type=float, default=0.1, help="initial deformation ε")
    ap.add_argument("--mu", type=float, default=1e-3, help="viscosity [Pa s] (small: Ohnesorge ≈ 0.01)")
    ap.add_argument("--tcap", type=float, default=5.0, help="run time in capillary times")
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args(argv)
    runtime.init("cpu", "f64", threads=args.threads)
    from taichi_isph import observers, scenarios
    from taichi_isph.simulation import Observer

    sim = scenarios.free_drop(args.dim, radius_dx=args.radius_dx, shape="ellipse", eps=args.eps, mu=args.mu)
    p = sim.params
    R = args.radius_dx * p.dx
    tc = scenarios.capillary_time(p.rho0, p.sigma, R)
    ts, ds = [], []
    sim.run(args.tcap * tc, [Observer(0.02 * tc, lambda s: (ts.append(s.t),
                                                            ds.append(observers.deformation(s.liquid_positions()))))],
            progress=False)
    crossings = observers.zero_crossings(ts, ds)
    if len(crossings) < 2:
        print(f"fewer than 2 zero crossings of the deformation in {args.tcap} t_cap: no period")
        return 1
    period = observers.oscillation_period(ts, ds)
    rayleigh = scenarios.rayleigh_period(args.dim, p.rho0, p.sigma, R)
    print(f"{args.dim}D R = {args.radius_dx:g} dx, N = {sim.n}: zero crossings at t/t_cap "
          f"{', '.join(f'{c / tc:.3f}' for c in crossings)}; period {period / rayleigh:.3f} × Rayleigh, "
          f"σ_eff/σ = {(rayleigh / period) ** 2:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
