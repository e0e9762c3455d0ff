"""Adaptive time step (physics.md §6): the smallest of the CFL, viscous, capillary, gravity and pressure limits.

    Δt ≤ min( c_CFL h/|u|max,  0.125 h²/ν,  0.25 √(ρ dx³ / (2πσ)),  0.25 √(h/|g|),  0.2 h √(ρ/|p|max) ) × safety

The pressure limit is this project's addition: at a free surface and at a wall the symmetric pressure
gradient leaves an uncompensated force of order p/(ρh) per unit mass, applied explicitly, so the step
must resolve its time scale h√(ρ/p). Measured in a 2D hydrostatic tank (h = 0.2 mm, p_max = 39 Pa,
so h√(ρ/p) = 1.0 ms): stable at Δt = 0.1 and 0.25 h√(ρ/p), slowly growing noise at 0.4, blow-up at
1.1 (the gravity limit alone); 0.2 keeps a margin. It uses the previous step's pressure.
"""

import math

import numpy as np
import taichi as ti

from .particles import LIQUID, WALL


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
        # the smallest state-independent limit [s] (viscous, capillary, gravity, dt_max), for the collapse test
        self.fixed_min = min(self.fixed.values()) * params.dt_safety
        self.binding = ""
        self.vmax = 0.0
        self.pmax = 0.0

    @ti.kernel
    def _maxima(self, n: ti.i32) -> ti.types.vector(2, float):
        vm, pm = 0.0, 0.0
        for i in range(n):
            if self.ps.kind[i] != WALL:  # liquid and moving grains
                ti.atomic_max(vm, self.ps.v[i].norm())
            if self.ps.kind[i] == LIQUID:
                ti.atomic_max(pm, ti.abs(self.ps.p[i]))
        return ti.Vector([vm, pm])

    def limit(self, n: int) -> float:
        vmax, pmax = self._maxima(n)
        self.vmax, self.pmax = float(vmax), float(pmax)
        if not math.isfinite(self.vmax):
            raise FloatingPointError(f"non-finite velocity (|u|max={self.vmax}) in the liquid")
        limits = dict(self.fixed)
        limits["cfl"] = self.p.cfl * self.p.h / self.vmax if self.vmax > 0 else math.inf
        limits["pressure"] = 0.2 * self.p.h * math.sqrt(self.p.rho0 / self.pmax) if self.pmax > 0 else math.inf
        self.binding = min(limits, key=limits.get)
        dt = limits[self.binding] * self.p.dt_safety
        if not math.isfinite(dt):
            raise ValueError("no time-step limit applies (no velocity, viscosity, σ, gravity or dt_max); "
                             "allowed: set dt_max > 0")
        return dt
