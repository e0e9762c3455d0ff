"""Projectile without drag: a toy validation case that exercises the protocol without the engine.

A point mass leaves the ground at speed v0 and elevation angle α under gravity g. Its range
R = v0² sin 2α / g, flight time T = 2 v0 sin α / g and apex height H = v0² sin² α / (2 g) are exact;
the simulation integrates the motion with explicit (forward) Euler on purpose, so the range and
flight time carry an O(Δt) error: y_n = v_y0 nΔt − g Δt² n(n−1)/2 lands one step late, δT ≈ Δt.
``max_height`` has a deliberately unattainable tolerance at the ci tier so that the failing path of
the runner and the report is exercised.

Reference: any mechanics text, e.g. H. Goldstein, C. Poole, J. Safko, *Classical Mechanics*, 3rd ed.,
Addison-Wesley (2002), ch. 1 (no figure; the formulas above).

Registered for tests only (``case_modules=`` or ``TAICHI_ISPH_EXTRA_CASES``), never from validation/.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from validation.protocol import Tolerance

NAME = "projectile"
REFERENCE = "H. Goldstein, C. Poole, J. Safko, Classical Mechanics, 3rd ed., Addison-Wesley (2002), ch. 1"
ASSUMPTIONS = [
    "No air drag: the textbook result is for vacuum, so the toy has none.",
    "Landing time by linear interpolation between the last two Euler steps: the reference is continuous.",
]


@dataclass(frozen=True)
class Params:
    v0: float = 20.0  # launch speed [m/s]
    angle_deg: float = 45.0  # elevation angle [deg]
    g: float = 9.81  # gravitational acceleration [m/s²]
    dt: float = 1.0e-3  # Euler time step [s]
    crash: str = ""  # test hook: "raise" → simulate() raises; "exit" → the process dies

    def __post_init__(self):
        if not self.v0 > 0:
            raise ValueError(f"parameter v0={self.v0!r} not allowed; allowed: v0 > 0 m/s")
        if not 0 < self.angle_deg < 90:
            raise ValueError(
                f"parameter angle_deg={self.angle_deg!r} not allowed; allowed: 0 < angle_deg < 90"
            )
        if not self.dt > 0:
            raise ValueError(f"parameter dt={self.dt!r} not allowed; allowed: dt > 0 s")
        if self.crash not in ("", "raise", "exit"):
            raise ValueError(f"parameter crash={self.crash!r} not allowed; allowed: '', 'raise', 'exit'")


TIERS = {
    "smoke": {"dt": 1.0e-2},
    "ci": {"dt": 1.0e-3},
    "paper": {"dt": 1.0e-5},
}

VARIANTS = {
    "ci": [{"angle_deg": 30.0}, {"angle_deg": 60.0}],
}


def simulate(params: Params, outdir: Path, arch_info) -> dict:
    if params.crash == "raise":
        raise RuntimeError("toy case asked to crash")
    if params.crash == "exit":
        os._exit(3)
    a = math.radians(params.angle_deg)
    x, y = 0.0, 0.0
    vx, vy = params.v0 * math.cos(a), params.v0 * math.sin(a)
    t, steps, y_max = 0.0, 0, 0.0
    xs, ys = [x], [y]
    while True:
        x_new, y_new = x + vx * params.dt, y + vy * params.dt  # forward Euler: old velocity
        vy -= params.g * params.dt
        t += params.dt
        steps += 1
        if y_new < 0.0:
            frac = y / (y - y_new)  # linear interpolation to y = 0
            t_land = t - params.dt + frac * params.dt
            x_land = x + frac * (x_new - x)
            break
        x, y = x_new, y_new
        y_max = max(y_max, y)
        if steps % 10 == 0:
            xs.append(x)
            ys.append(y)
    xs.append(x_land)
    ys.append(0.0)
    (outdir / "trajectory.csv").write_text("".join(f"{u},{v}\n" for u, v in zip(xs, ys, strict=True)))
    return {
        "metrics": {"range": x_land, "flight_time": t_land, "max_height": y_max, "steps": steps},
        "series": {"x": xs, "y": ys},
        "backend": arch_info.backend,
    }


def reference(params: Params) -> dict[str, float]:
    a = math.radians(params.angle_deg)
    v0, g = params.v0, params.g
    return {
        "range": v0**2 * math.sin(2 * a) / g,
        "flight_time": 2 * v0 * math.sin(a) / g,
        "max_height": (v0 * math.sin(a)) ** 2 / (2 * g),
    }


_EULER = "forward Euler lands ≈ one step late: |δT|/T ≈ Δt/T"
TOLERANCES = {
    "smoke": {
        "range": Tolerance("rel", 2e-2, f"{_EULER} ≈ 3.5e-3 at Δt = 1e-2 s, 45°"),
        "flight_time": Tolerance("rel", 2e-2, f"{_EULER} ≈ 3.5e-3 at Δt = 1e-2 s, 45°"),
        "max_height": Tolerance("rel", 2e-2, "Euler apex error ≈ v_y0 Δt / (2H) ≈ 7e-3 at Δt = 1e-2 s"),
    },
    "ci": {
        "range": Tolerance("rel", 2e-3, f"{_EULER} ≤ 4.9e-4 at Δt = 1e-3 s, 30°–60°"),
        "flight_time": Tolerance("rel", 2e-3, f"{_EULER} ≤ 4.9e-4 at Δt = 1e-3 s, 30°–60°"),
        "max_height": Tolerance(
            "abs", 1e-9, "deliberately below Euler's O(Δt) apex error: must fail (red path)"
        ),
        "combined/range_ratio": Tolerance("abs", 2e-3, "R(30°)/R(60°) = sin 60°/sin 120° = 1, Euler error each"),
    },
    "paper": {
        "range": Tolerance("rel", 1e-4, f"{_EULER} ≤ 4.9e-6 at Δt = 1e-5 s"),
        "flight_time": Tolerance("rel", 1e-4, f"{_EULER} ≤ 4.9e-6 at Δt = 1e-5 s"),
    },
}

PAPER = {
    "range": 40.77,  # R for v0 = 20 m/s, 45°, g = 9.81 m/s² (rounded, as a paper would)
    "angle_deg=30/range": 35.31,
    "angle_deg=60/range": 35.31,
}


def combine(measured: dict) -> tuple[dict, dict]:
    """Across the ci variants: R(30°)/R(60°), exactly 1 (complementary angles)."""
    a, b = measured.get("angle_deg=30", {}), measured.get("angle_deg=60", {})
    if "range" not in a or "range" not in b:
        return {}, {}
    return {"range_ratio": a["range"] / b["range"]}, {"range_ratio": 1.0}


def figures(result: dict, outdir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3))
    for label, s in result["series"].items():
        if s:
            ax.plot(s["x"], s["y"], label=label)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend()
    path = Path(outdir) / "trajectory.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return [path]
