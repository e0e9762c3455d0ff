"""Laminar viscosity of Morris, Fox & Zhu (1997), J. Comput. Phys. 136, 214, eq. 8 (paper eq. 2):

    a_i += Σ_j m (μ_i + μ_j)/(ρ_i ρ_j) · r_ij·∇_iW_ij / (r_ij² + 0.01 h²) · (u_i − u_j)

No slip: wall and body particles carry the wall (rigid) velocity. Pairwise antisymmetric, so the
force on a body particle from the liquid is the exact reaction of the force on the liquid.
"""

import taichi as ti

from . import kernels
from .particles import LIQUID


@ti.data_oriented
class MorrisViscosity:
    def __init__(self, particles, neighbours, params):
        self.ps, self.nb = particles, neighbours
        self.h = params.h
        self.a_d = kernels.alpha(params.dim, params.h)
        self.c = params.mass * 2.0 * params.mu / params.rho0**2

    @ti.kernel
    def add(self, n: ti.i32):
        x, v, kind = ti.static(self.ps.x, self.ps.v, self.ps.kind)
        nb = self.nb
        for i in range(n):
            if kind[i] != 1:  # liquid and body particles (walls need no force)
                acc = ti.Vector.zero(float, x.n)
                for k in range(nb.nn_kernel[i]):
                    j = nb.nbr[i, k]
                    if kind[i] == LIQUID or kind[j] == LIQUID:
                        r_ij = nb.disp(x[i], x[j])
                        r = r_ij.norm()
                        f = r * kernels.dw_dr(r, self.h, self.a_d) / (r * r + 0.01 * self.h * self.h)
                        acc += self.c * f * (v[i] - v[j])
                self.ps.a[i] += acc
