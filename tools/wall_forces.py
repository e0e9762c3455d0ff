"""What holds the capillary rise up: the plates' vertical force on the gap liquid, by interaction and height.

Runs the ``capillary_rise`` case (one width, ci tier unless ``--set`` says otherwise), and over the last quarter
of the run sums the vertical force of each plate's WALL particles on the liquid between the plates, split into
the pairwise adhesion (eq. 3, s_sl), the pressure pairs (the symmetric gradient, with the wall pressure the
engine uses: ``SimParams.wall_pressure``) and the viscous pairs (Morris), per height bin of dx measured from
the gap's mean liquid height. Units: σ cos θ0 per plate face (what Jurin's law has each face hold up).

For a flat wall the adhesion's vertical force vanishes by symmetry except at the plates' bottom edges, and so
should the pressure's except for the hydrostatic share of the liquid beside the wall. A peak at the contact
line is a tangential line force of the wall model itself (docs/measurements.md, "A tangential line force at the
contact line"). Example (≈ 1 min):

    .venv/bin/python tools/wall_forces.py --width 1.0e-3 --set wall_pressure=local --set adhesion_ratio=0.913
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def wall_pair_forces(sim, walls: np.ndarray, state: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The force of the WALL particles ``walls`` on each liquid particle, by interaction: (liquid indices (m,),
    forces (m, 3, dim) [N per unit depth in 2D]: adhesion (eq. 3, s_sl), pressure pairs (the symmetric gradient
    with the wall pressure the run uses: ``SimParams.wall_pressure``), viscous pairs (Morris)). NumPy, from the
    Simulation's state (``sim.state()`` unless given); liquid particles with no such wall within reach have zero
    forces."""
    from scipy.spatial import cKDTree

    from taichi_isph import kernels
    from taichi_isph.calibration import central_pair_forces
    from taichi_isph.particles import LIQUID

    sp = sim.params
    rc, h, m, dim = sp.rc, sp.h, sp.mass, sp.dim
    c_visc = m * 2.0 * sp.mu / sp.rho0**2
    g = np.asarray(sp.gravity, dtype=float)
    st = state if state is not None else sim.state()
    x, v, pr, kind = st["x"], st["v"], st["p"], st["kind"]
    liq = np.flatnonzero(kind == LIQUID)
    out = np.zeros((liq.size, 3, dim))
    for li, js in enumerate(cKDTree(x[liq]).query_ball_tree(cKDTree(x[walls]), max(rc, 2.0 * h))):
        if not js:
            continue
        i, j = liq[li], walls[np.asarray(js)]
        r = x[i] - x[j]
        d = np.linalg.norm(r, axis=1)
        # local: p_w^(i) = β_w p_i + ρ (g − a_w)·(x_w − x_i), fixed walls (a_w = 0); solved: the wall's own p
        pj = sim.pressure.wall_share * pr[i] - sp.rho0 * (r @ g) if sp.wall_pressure == "local" else pr[j]
        f_adh, f_pres = central_pair_forces(sp, sim.strengths.s_sl, d, pr[i] + pj)
        out[li, 0] = (f_adh[:, None] * r).sum(0)
        out[li, 1] = (f_pres[:, None] * r).sum(0)
        gw = np.where(d < 2.0 * h, kernels.dw_dr_np(d, h, dim) / np.maximum(d, 1e-30), 0.0)
        out[li, 2] = ((m * c_visc * d**2 * gw / (d**2 + 0.01 * h * h))[:, None] * (v[i] - v[j])).sum(0)
    return liq, out


def plate_forces(sim, lay, p) -> tuple[dict, np.ndarray, dict]:
    """(totals per (plate, side) of the vertical [adhesion, pressure, viscous] in N/m, gap profile per dx bin,
    heights)."""
    from taichi_isph.particles import LIQUID, WALL
    from validation import capillary_rise as cr

    dx = lay["dx"]
    st = sim.state()  # one copy from the fields for both plates
    x, kind = st["x"], st["kind"]
    heights = cr.measure(x[kind == LIQUID], lay)
    totals, profile = {}, np.zeros((120, 3))
    for k, (a, b, y0, _y1) in enumerate(lay["plates"]):
        walls = np.flatnonzero((kind == WALL) & (x[:, 0] > a - 1e-6 * dx) & (x[:, 0] < b + 1e-6 * dx)
                               & (x[:, 1] > y0 - 0.5 * dx))
        liq, f = wall_pair_forces(sim, walls, st)
        fy = f[:, :, 1]
        in_gap = (x[liq, 0] > lay["x_gap_lo"]) & (x[liq, 0] < lay["x_gap_hi"])
        totals[(k, "gap")] = fy[in_gap].sum(0)
        totals[(k, "outside")] = fy[~in_gap].sum(0)
        bins = np.floor((x[liq, 1] - heights["gap"]) / dx).astype(int) + 100
        ok = in_gap & (bins >= 0) & (bins < 120)
        np.add.at(profile, bins[ok], fy[ok])
    return totals, profile, heights


def main(argv=None) -> int:
    from taichi_isph import runtime

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--width", type=float, default=1.0e-3, help="plate gap w [m] (one of the case's widths)")
    ap.add_argument("--tier", default="ci")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a capillary_rise Params field (repeatable)")
    ap.add_argument("--samples", type=int, default=12, help="states averaged over the last quarter")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    runtime.init("cpu", "f64", threads=a.threads)
    from validation import capillary_rise as cr
    from validation.cli import parse_sets
    from validation.protocol import resolve_params

    p = resolve_params(cr, a.tier, {"width": a.width, "t_end": cr._CI_T_END[a.width]}, parse_sets(a.set))
    sim, lay = cr.build(p)
    sim.run(0.75 * p.t_end, progress=False)
    acc, prof, hs = {}, 0.0, []
    for k in range(a.samples):
        sim.run((0.75 + 0.25 * (k + 1) / a.samples) * p.t_end, progress=False)
        tot, pr, heights = plate_forces(sim, lay, p)
        acc = {key: acc.get(key, 0.0) + val / a.samples for key, val in tot.items()}
        prof = prof + pr / a.samples
        hs.append(heights)
    unit = p.sigma * math.cos(math.radians(p.theta0))
    h_bar = float(np.mean([x["gap"] - x["level"] for x in hs]))
    level = float(np.mean([x["level"] for x in hs]))
    h_ref = cr.mean_rise(p)
    cos_rise = h_bar * p.rho * p.g * p.width / (2.0 * p.sigma)
    beta = sim.strengths.s_sl / sim.strengths.s_ll
    print(f"w = {1e3 * p.width:.2f} mm, wall_pressure = {sim.params.wall_pressure}, β = {beta:.4f}: "
          f"h̄ = {1e3 * h_bar:.4f} mm against Jurin's {1e3 * h_ref:.4f} mm "
          f"({100 * (h_bar / h_ref - 1):+.2f} %), θ from the rise {math.degrees(math.acos(min(1.0, cos_rise))):.1f}°, "
          f"outer menisci {cr.outer_meniscus_angle(sim.liquid_positions(), lay, p, level):.1f}°")
    print("vertical force of the plates on the liquid [σ cos θ0 per face]: adhesion, pressure, viscous, total")
    for key in sorted(acc):
        f = acc[key] / unit
        print(f"  plate {key[0]} on the liquid {key[1]:8s}", " ".join(f"{z:+8.4f}" for z in f), f"{f.sum():+8.4f}")
    per_face = prof / 2.0 / unit  # two faces of the gap
    print("gap liquid by height (y − h_gap)/dx: per face, and summed from the top down")
    cum = np.cumsum(per_face[::-1], axis=0)[::-1]
    for b in np.flatnonzero(np.any(per_face != 0.0, axis=1)):
        print(f"  {b - 100:+4d}", " ".join(f"{z:+8.4f}" for z in per_face[b]), " |",
              " ".join(f"{z:+8.4f}" for z in cum[b]))
    top = np.flatnonzero(np.arange(120) - 100 >= -6)  # the top 6 dx: the contact line's band
    print(f"contact-line band (top 6 dx), per face: pressure {per_face[top, 1].sum():+.4f}, adhesion "
          f"{per_face[top, 0].sum():+.4f}, viscous {per_face[top, 2].sum():+.4f} σ cos θ0")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
