"""Laminar viscosity, two SPH forms (choose with ``SimParams.viscosity``).

* ``morris`` — Morris, Fox & Zhu (1997), J. Comput. Phys. 136, 214, eq. 8; the paper's eq. 2:
      a_i += Σ_j m (μ_i + μ_j)/(ρ_i ρ_j) · r_ij·∇_iW_ij / (r_ij² + 0.01 h²) · (u_i − u_j)
  Antisymmetric (conserves linear momentum) but not central: angular momentum only to O(h²).
* ``monaghan`` — Monaghan (2005), Rep. Prog. Phys. 68, 1703, eq. 6.24 (Español & Revenga 2003):
      a_i += Σ_j m (d + 2)(μ_i + μ_j)/(ρ_i ρ_j) · (u_ij·r_ij)/(r_ij² + 0.01 h²) · ∇_iW_ij
  Central, so it conserves linear *and* angular momentum exactly (free rigid grains).

No slip: wall and body particles carry the wall (rigid) velocity. Both forms are pairwise antisymmetric,
so the force on a body particle from the liquid is the exact reaction of the force on the liquid.
Free slip (``SimParams.wall_slip = "free"``): liquid–WALL pairs carry no viscous force, so a fixed wall exerts
only normal (pressure) and pairwise forces; grains (BODY) stay no-slip. A symmetry plane, or a diagnostic: a
contact line on a free-slip wall is not held by the wall's shear, so a shape's static angle is reached from
either side (docs/measurements.md, "The contact line on a free-slip wall").
"""

import taichi as ti

from . import kernels
from .particles import LIQUID, WALL


@ti.data_oriented
class _PairViscosity:
    def __init__(self, particles, neighbours, params):
        self.ps, self.nb = particles, neighbours
        self.h = params.h
        self.a_d = kernels.alpha(params.dim, params.h)
        self.c = params.mass * 2.0 * params.mu / params.rho0**2
        self.dim = params.dim
        self.free_slip = params.wall_slip == "free"  # a constant of the compiled kernels

    @ti.kernel
    def add(self, n: ti.i32):
        """a_i += the viscous acceleration (a kernel of its own; the Simulation's step runs ``accumulate`` inside
        its predictor's kernel)."""
        self.accumulate(n)

    @ti.func
    def accumulate(self, n):
        x, v, kind = ti.static(self.ps.x, self.ps.v, self.ps.kind)
        nb = self.nb
        for i in range(n):
            if kind[i] != WALL:  # liquid and body particles (fixed walls need no force)
                acc = ti.Vector.zero(float, x.n)
                k0, k1 = nb.row(i)
                for k in range(k0, k1):
                    j = nb.nbr[k]
                    if (kind[i] == LIQUID or kind[j] == LIQUID) and not (ti.static(self.free_slip) and kind[j] == WALL):
                        r_ij = nb.disp(x[i], x[j])
                        acc += self.pair(r_ij, v[i] - v[j])
                self.ps.a[i] += acc


@ti.data_oriented
class MorrisViscosity(_PairViscosity):
    @ti.func
    def pair(self, r_ij, u_ij):
        r2 = r_ij.norm_sqr()
        f = r2 * kernels.dw_dr_over_r(ti.sqrt(r2), self.h, self.a_d) / (r2 + 0.01 * self.h * self.h)
        return self.c * f * u_ij


@ti.data_oriented
class MonaghanViscosity(_PairViscosity):
    @ti.func
    def pair(self, r_ij, u_ij):
        r2 = r_ij.norm_sqr()
        grad = kernels.dw_dr_over_r(ti.sqrt(r2), self.h, self.a_d) * r_ij
        return self.c * (self.dim + 2) * u_ij.dot(r_ij) / (r2 + 0.01 * self.h * self.h) * grad


VISCOSITY_MODELS = {"morris": MorrisViscosity, "monaghan": MonaghanViscosity}
