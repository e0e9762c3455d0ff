"""Adaptive time step (physics.md §6): the smallest of the CFL, viscous, capillary and gravity limits.

    Δt ≤ min( c_CFL h/|u|max,  0.125 h²/ν,  0.25 √(ρ dx³ / (2πσ)),  0.25 √(h/|g|) ) × safety
"""

import math

import numpy as np
import taichi as ti

from .particles import LIQUID


@ti.data_oriented
class TimeStep:
    def __init__(self, particles, params):
        self.ps, self.p = particles, params
        nu = params.mu / params.rho0
        g = float(np.linalg.norm(params.gravity))
        h, dx = params.h, params.dx
        self.fixed = {
            "viscous": 0.125 * h * h / nu if nu > 0 else math.inf,
            "capillary": 0.25 * math.sqrt(params.rho0 * dx**3 / (2 * math.pi * params.sigma))
            if params.sigma > 0 else math.inf,
            "gravity": 0.25 * math.sqrt(h / g) if g > 0 else math.inf,
            "dt_max": params.dt_max / params.dt_safety,
        }
        self.binding = ""
        self.vmax = 0.0

    @ti.kernel
    def _vmax(self, n: ti.i32) -> float:
        m = 0.0
        for i in range(n):
            if self.ps.kind[i] == LIQUID:
                ti.atomic_max(m, self.ps.v[i].norm())
        return m

    def limit(self, n: int) -> float:
        self.vmax = float(self._vmax(n))
        if not math.isfinite(self.vmax):
            raise FloatingPointError(f"non-finite velocity (|u|max={self.vmax}) in the liquid")
        limits = dict(self.fixed)
        limits["cfl"] = self.p.cfl * self.p.h / self.vmax if self.vmax > 0 else math.inf
        self.binding = min(limits, key=limits.get)
        dt = limits[self.binding] * self.p.dt_safety
        if not math.isfinite(dt):
            raise ValueError("no time-step limit applies (no velocity, viscosity, σ, gravity or dt_max); "
                             "allowed: set dt_max > 0")
        return dt
