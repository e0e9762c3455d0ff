"""Wendland C2 smoothing kernel (Wendland 1995; physics.md §2), support 2h, q = r/h:

    W(q) = α_d (1 − q/2)⁴ (2q + 1),     α_2 = 7/(4πh²),  α_3 = 21/(16πh³)
    dW/dq = −5 α_d q (1 − q/2)³,         ∇_i W_ij = (dW/dr) r_ij / r

Taichi functions for the engine and NumPy twins for tests and observers.
"""

import math

import numpy as np
import taichi as ti


def alpha(dim: int, h: float) -> float:
    """Normalisation α_d of the Wendland C2 kernel."""
    if dim == 2:
        return 7.0 / (4.0 * math.pi * h * h)
    if dim == 3:
        return 21.0 / (16.0 * math.pi * h**3)
    raise ValueError(f"dim={dim} not allowed; allowed: 2 or 3")


@ti.func
def w(r, h, a_d):
    """W(r) for r ≥ 0 with normalisation a_d = alpha(dim, h)."""
    q = r / h
    res = 0.0
    if q < 2.0:
        t = 1.0 - 0.5 * q
        res = a_d * t * t * t * t * (2.0 * q + 1.0)
    return res


@ti.func
def dw_dr(r, h, a_d):
    """dW/dr (≤ 0) = r · dw_dr_over_r(r): one formula for both (the engine calls dw_dr_over_r)."""
    return r * dw_dr_over_r(r, h, a_d)


@ti.func
def dw_dr_over_r(r, h, a_d):
    """(dW/dr)/r = −5 α_d t³/h² (t = 1 − q/2, 0 beyond the support): ∇_i W_ij = dw_dr_over_r(r) r_ij with no
    division by r (q/r = 1/h) and no branch (bench/README.md, "The kernel gradient without a division by r")."""
    t = ti.max(1.0 - 0.5 * r / h, 0.0)
    return -5.0 * a_d / (h * h) * t * t * t


def w_np(r, h: float, dim: int):
    q = np.asarray(r, dtype=float) / h
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    return alpha(dim, h) * t**4 * (2.0 * q + 1.0)


def dw_dr_np(r, h: float, dim: int):
    q = np.asarray(r, dtype=float) / h
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    return -5.0 * alpha(dim, h) * q * t**3 / h


def grad_w_np(r_ij: np.ndarray, h: float, dim: int) -> np.ndarray:
    """∇_i W_ij for displacement vectors r_ij = x_i − x_j of shape (..., dim)."""
    r = np.linalg.norm(r_ij, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(r > 0, dw_dr_np(r, h, dim) / r, 0.0)
    return f[..., None] * r_ij
