"""Lattice shear modulus of the resting SPH particle liquid, per pairwise-force profile (physics.md §10).

Issue "pairwise-force profiles compared": with the paper's cosine force the resting particle liquid is an
elastic solid. This tool predicts that stiffness *before* a run, from lattice sums alone.

Model
-----
Particles sit on the perfect square (2D) or simple cubic (3D) lattice of spacing dx, volume V = dx^d each.
Two pair potentials act between them:

* the pairwise force F(r) = s f(r/r_c) (positive = repulsive), potential φ_s(r) = ∫_r^{r_c} F dr';
* the symmetric SPH pressure gradient −Σ_j m (p_i/ρ² + p_j/ρ²)∇_iW_ij acting on the uniform bulk pressure
  P0. With p ≡ P0 it is the pair force −2 P0 V² ∇_iW_ij, i.e. the repulsive potential φ_p = 2 P0 V² W(r).
  In ISPH the pressure Poisson solve absorbs the cohesive virial pressure P_v of the pairwise force, so
  P0 = −P_v (by default the mean-field P_v of ``capillary.virial_pressure``; ``p0="lattice"`` instead
  takes the P0 that makes the total lattice stress vanish, which is what a free drop settles to).

Which modulus
-------------
The lattice is pre-stressed: each potential alone carries a large stress (the pairwise part a tension
≈ P_v, the pressure part a compression ≈ P0), only their sum is ≈ 0. We compute, per particle and
exactly on the lattice,

    G = (1/V) ∂²e/∂γ²  at γ = 0,    e(γ) = ½ Σ_j φ(|R_j + γ (b·R_j) a|),

the second derivative of the energy density under the volume-preserving simple shear x → x + γ (b·x) a
(a ⟂ b unit vectors). Written out,

    G = (1/2V) Σ_j [ (φ'' − φ'/r) (a·R)²(b·R)²/r² + (φ'/r) (b·R)² ] = C^Born_abab + σ_bb,

i.e. the Born (affine) elastic constant *plus* the pre-stress term σ_bb = (1/2V) Σ (φ'/r)(b·R)² (tension
positive). For a hydrostatic pre-stress σ = −P I this equals the Birch / Wallace stress–strain coefficient
B_abab = C_abab − P that governs shear waves and the stability of the stressed lattice, so it is the
shear modulus an oscillating drop feels. Because the sum is linear in φ, G splits exactly into
G_pair (from φ_s, which carries +|P_v| of pre-stress stiffening) and G_pressure (from φ_p, which carries
−P0). Two orientations: "xy" (a = x̂, b = ŷ; C44-like) and "45" (a, b rotated 45° about z; (C11−C12)/2-
like). The square/cubic lattice is anisotropic; we report the smaller (the softer shear decides whether
a drop relaxes). Only the affine part is computed: the square and simple-cubic lattices have one
particle per cell, so every particle is a centre of inversion and there is no internal relaxation.

Kink at the cutoff. The cosine force has F(r_c) = 0 but F'(r_c) ≠ 0, so φ'' jumps at r_c, and lattice
points lie exactly on r = r_c for integer r_c/dx. A shear moves such a point inside for one sign of γ and
outside for the other. We give those pairs half weight in the φ'' term. For the "xy" and "45" shears a
mirror of the lattice maps γ → −γ, so e(γ) = e(−γ) and half of the shell moves in on either side: the half
weight then gives the exact curvature on both sides; for other angles it gives the mean of the two
one-sided curvatures. ``G_cutoff_shell_over_P0`` reports that term (zero for the smooth well, f'(1) = 0).

Checks. ``fd_*``: the same G from the energy per particle at γ = ±δ, D(δ) = [e(δ) + e(−δ) − 2e(0)]/(δ²V),
summed over the lattice directly. Each pair's energy change is integrated from the force along its own
path r(0) → r(±δ) (Gauss–Legendre, clipped at r_c and 2h), which avoids the cancellation in
φ(r+Δr) − φ(r). The cutoff shell adds a non-analytic |γ|³ term to e(γ), i.e. an O(δ) error in D, which
the Richardson step 2D(δ) − D(2δ) removes; FD and analytic G agree to ≲ 1e-6 (``fd_rel_err``). Also
reported: the bulk-modulus analogue K = −V dP/dV under uniform dilation (the lattice's own, without the
PPE, which makes the ISPH liquid incompressible anyway; K = V d²e/dV²), the residual total lattice
pressure (how well P0 = −P_v balances the lattice), and G/(σ/R), the elastic over the capillary stress at
drop radius R (σ/R in 2D and 3D alike), with σ = κ σ_mf (``capillary.mean_field_sigma``, κ the σ_eff/σ_mf
calibration, 1 unless given).

Results, and how they compare with physics.md §10 (2D, cosine, r_c = 4 dx, h = 1.3 dx: "G ≈ 0.27 P0 from
the pairwise force plus 0.11 P0 from the pressure gradient", 12× σ/R at R = 20 dx; 0.02 P0 pressure part
at h = 1.5 dx; cosine "≈ 0.15 P0 even at r_c = 8 dx"):

* The §10 numbers are the **45° shear** (equivalently the pure shear x → (1+ε)x, y → y/(1+ε) along the
  lattice axes, the mode of an ellipse aligned with the lattice): here G_pair = 0.253, G_pressure = 0.109,
  total 0.362 P0 = 11.6 σ/R; pressure part 0.023 P0 at h = 1.5 dx; 0.175 P0 at (8, 1.5) dx. Agreement.
* The **xy shear** (C44-like) is much softer and is the one reported as G_total: 0.117 P0 = 3.7 σ/R at
  (4, 1.3) dx, with a pressure part of only +0.004 P0. The square lattice's shear modulus varies as
  G(θ) = G_xy + (G_45 − G_xy) sin²2θ, so these two are its extremes (tested).
* The cosine's G_xy changes sign with r_c/dx: negative (the square lattice is unstable to that shear)
  at r_c = 3 and 6 dx (and 4.5 dx), so its rest state is not a square lattice there at all.
* The smooth well at (6, 2.0) dx: G_xy = 0.004 P0, G_45 = 0.007 P0, 27× (xy) and 52× (45°) below the
  cosine at (4, 1.3) dx.
* At r_c = 2h the smooth well, f = −q(1−q)³, has exactly the shape of the Wendland C2 gradient
  q(1 − q/2)³ with opposite sign, and P0 = −P_v makes the pressure pair force cancel it identically:
  every modulus is 0 there (smooth (3, 1.5), (4, 2.0)) and so is the capillary force in the bulk; this is
  the σ collapse at h/r_c → 0.5 of physics.md §2, §11.

Usage::

    python tools/shear_modulus.py --profile cosine --dim 2 --rc 4 --h 1.3 [--R 20] [--json out.json]
    python tools/shear_modulus.py --table
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

try:
    from taichi_isph.capillary import get_profile, mean_field_sigma, virial_pressure
except ModuleNotFoundError:  # run from a checkout without the package installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from taichi_isph.capillary import get_profile, mean_field_sigma, virial_pressure

# ------------------------------------------------------------------------------------------------------
# Wendland C2 kernel, support 2h (physics.md §2); a local NumPy copy, so the tool needs no engine kernels
# ------------------------------------------------------------------------------------------------------
_ALPHA = {2: lambda h: 7.0 / (4.0 * math.pi * h**2), 3: lambda h: 21.0 / (16.0 * math.pi * h**3)}


def wendland_c2(r, h: float, dim: int):
    """W(r), dW/dr, d²W/dr² of the Wendland C2 kernel: W = α_d (1 − q/2)^4 (2q + 1), q = r/h ≤ 2."""
    q = np.asarray(r, dtype=float) / h
    a = _ALPHA[dim](h)
    inside = q < 2.0
    t = np.where(inside, 1.0 - 0.5 * q, 0.0)
    w = a * t**4 * (2.0 * q + 1.0)
    dw = -5.0 * a * q * t**3 / h
    d2w = -5.0 * a * t**2 * (1.0 - 2.0 * q) / h**2
    return np.where(inside, w, 0.0), np.where(inside, dw, 0.0), np.where(inside, d2w, 0.0)


# ------------------------------------------------------------------------------------------------------
# profile derivatives f'(q) (left limit at q = 1); analytic for the known profiles, numerical otherwise
# ------------------------------------------------------------------------------------------------------
_SHAPE_DERIVATIVE = {
    "cosine": lambda q: -1.5 * math.pi * np.sin(1.5 * math.pi * q),       # f = cos(3πq/2)
    "smooth": lambda q: (1.0 - q) ** 2 * (4.0 * q - 1.0),                  # f = −q(1−q)³
}


def _numerical_derivative(profile, q: np.ndarray, step: float = 1e-3) -> np.ndarray:
    """Fourth-order finite difference of profile.shape; backward stencil near the cutoff (no straddle)."""
    f = profile.shape
    central = (-f(q + 2 * step) + 8 * f(q + step) - 8 * f(q - step) + f(q - 2 * step)) / (12 * step)
    qb = np.minimum(q, 1.0)
    backward = (25 * f(qb) - 48 * f(qb - step) + 36 * f(qb - 2 * step) - 16 * f(qb - 3 * step)
                + 3 * f(qb - 4 * step)) / (12 * step)
    return np.where(q + 2 * step <= 1.0, central, backward)


def shape_derivative(profile, q) -> np.ndarray:
    """f'(q) for 0 ≤ q ≤ 1 (the left limit at q = 1); 0 beyond the cutoff."""
    q = np.asarray(q, dtype=float)
    deriv = _SHAPE_DERIVATIVE.get(profile.name)
    if deriv is None:
        d = _numerical_derivative(profile, q)
    else:  # guard against capillary.py changing a profile under the same name
        qt = np.linspace(0.05, 0.95, 7)
        if not np.allclose(deriv(qt), _numerical_derivative(profile, qt), rtol=1e-6, atol=1e-8):
            raise RuntimeError(f"analytic f'(q) of profile {profile.name!r} does not match its shape()")
        d = deriv(q)
    return np.where(q <= 1.0, d, 0.0)


# ------------------------------------------------------------------------------------------------------
# lattice sums
# ------------------------------------------------------------------------------------------------------
def lattice_vectors(dim: int, radius: float) -> np.ndarray:
    """Integer lattice vectors n ≠ 0 with |n| ≤ radius (square / simple cubic lattice, units of dx)."""
    m = int(math.ceil(radius))
    axes = np.arange(-m, m + 1)
    n = np.stack(np.meshgrid(*([axes] * dim), indexing="ij"), axis=-1).reshape(-1, dim)
    n2 = (n**2).sum(axis=1)
    keep = (n2 > 0) & (n2 <= radius**2 * (1 + 1e-12))
    return n[keep].astype(float)


def _shear_frame(dim: int, orientation: str | float) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (a, b) of the shear x → x + γ (b·x) a: "xy" (a = x̂, b = ŷ), "45", or an angle in
    degrees by which (x̂, ŷ) is turned about z."""
    if orientation == "xy":
        angle = 0.0
    elif orientation == "45":
        angle = 45.0
    elif isinstance(orientation, (int, float)) and not isinstance(orientation, bool):
        angle = float(orientation)
    else:
        raise ValueError(
            f"orientation={orientation!r} not allowed; allowed: 'xy', '45' or an angle in degrees"
        )
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    a, b = np.zeros(dim), np.zeros(dim)
    a[:2], b[:2] = (c, s), (-s, c)
    return a, b


_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


class _Lattice:
    """The two pair potentials on one lattice, in physical units (dx, s, P0 as given)."""

    def __init__(self, profile, dim: int, rc: float, h: float, dx: float, s: float, p0: float):
        self.profile, self.dim, self.rc, self.h, self.dx, self.s, self.p0 = profile, dim, rc, h, dx, s, p0
        self.vol = dx**dim
        reach = max(rc, 2.0 * h) / dx
        self.n = lattice_vectors(dim, reach + 1.0)             # +1 dx: neighbours that a shear may pull in
        self.R = self.n * dx
        rn = np.sqrt((self.n**2).sum(axis=1))
        self.on_cutoff = np.abs(rn - rc / dx) <= 1e-9 * (rc / dx)
        self.q = np.where(self.on_cutoff, 1.0, rn / (rc / dx))  # exact 1 on the shell, whatever dx is
        self.r = self.q * rc
        # φ_s' = −F, φ_s'' = −F' (half weight on the cutoff shell: mean of the one-sided curvatures)
        f = np.where(self.q <= 1.0, self.profile.shape(np.minimum(self.q, 1.0)), 0.0)
        fp = shape_derivative(profile, self.q) * np.where(self.on_cutoff, 0.5, 1.0)
        self.d1 = {"pair": -s * f, "pressure": None}
        self.d2 = {"pair": -s * fp / rc, "pressure": None}
        _, dw, d2w = wendland_c2(self.r, h, dim)
        self.d1["pressure"] = 2.0 * p0 * self.vol**2 * dw      # φ_p = 2 P0 V² W
        self.d2["pressure"] = 2.0 * p0 * self.vol**2 * d2w

    # --- forces along r, for the finite-difference energies -----------------------------------------
    def force(self, part: str, r: np.ndarray) -> np.ndarray:
        """F = −φ'(r) of one part (positive = repulsive)."""
        if part == "pair":
            return self.s * self.profile.shape(r / self.rc)
        return -2.0 * self.p0 * self.vol**2 * wendland_c2(r, self.h, self.dim)[1]

    def _delta_phi(self, part: str, r0: np.ndarray, dr: np.ndarray) -> np.ndarray:
        """φ(r0 + dr) − φ(r0) = −∫_{r0}^{r0+dr} F dr per pair, over the part of the path inside the cutoff
        (F ≡ 0 beyond it), so that the integrand is smooth. The path's length is taken from ``dr``
        itself, never from a difference of radii, so a tiny dr keeps its full relative precision."""
        cut = self.rc if part == "pair" else 2.0 * self.h
        inside = r0 <= cut
        start = np.where(inside, r0, cut)
        length = np.where(
            inside,
            np.where(dr <= 0.0, dr, np.minimum(dr, cut - r0)),
            np.where(r0 + dr < cut, r0 + dr - cut, 0.0),
        )
        nodes = start[:, None] + 0.5 * length[:, None] * (1.0 + _GL_X[None, :])
        return -0.5 * length * (self.force(part, nodes) * _GL_W[None, :]).sum(axis=1)

    def energy_change(self, part: str, gamma: float, orientation: str) -> float:
        """e(γ) − e(0) per particle, from the lattice sum of pair energies (½ Σ_j Δφ_j)."""
        a, b = _shear_frame(self.dim, orientation)
        X, Y = self.R @ a, self.R @ b
        r0 = self.r                                         # exactly r_c on the cutoff shell
        du = 2.0 * gamma * X * Y + gamma**2 * Y**2          # r(γ)² − r0²
        dr = du / (np.sqrt(r0**2 + du) + r0)                # r(γ) − r0 without cancellation
        return 0.5 * float(self._delta_phi(part, r0, dr).sum())

    def second_difference(self, part: str, delta: float, orientation: str | float) -> float:
        """[e(δ) + e(−δ) − 2e(0)] / (δ² V): the finite-difference twin of :meth:`shear`'s G."""
        e_plus = self.energy_change(part, delta, orientation)
        e_minus = self.energy_change(part, -delta, orientation)
        return (e_plus + e_minus) / (delta**2 * self.vol)

    # --- analytic lattice sums ------------------------------------------------------------------------
    def shear(self, part: str, orientation: str) -> dict:
        """(1/V) ∂²e/∂γ² = C^Born_abab + σ_bb, and its two terms separately."""
        a, b = _shear_frame(self.dim, orientation)
        X, Y = self.R @ a, self.R @ b
        r, d1, d2 = self.r, self.d1[part], self.d2[part]
        born = 0.5 * np.sum((d2 - d1 / r) * X**2 * Y**2 / r**2) / self.vol
        prestress = 0.5 * np.sum(d1 / r * Y**2) / self.vol
        shell = 0.5 * np.sum(np.where(self.on_cutoff, d2, 0.0) * X**2 * Y**2 / r**2) / self.vol
        return {"G": born + prestress, "born": born, "prestress": prestress, "cutoff_shell": shell}

    def pressure(self, part: str) -> float:
        """Virial pressure P = −(1/2dV) Σ r φ' (positive = compressive)."""
        return -0.5 * float(np.sum(self.r * self.d1[part])) / (self.dim * self.vol)

    def bulk_modulus(self, part: str) -> float:
        """K = −V dP/dV = V d²e/dV² under uniform dilation R → λR."""
        d, r = self.dim, self.r
        s2 = 0.5 * np.sum(r**2 * self.d2[part])
        s1 = 0.5 * np.sum(r * self.d1[part])
        return float(s2 - (d - 1) * s1) / (d**2 * self.vol)


def _setup(profile_name: str, dim: int, rc_over_dx: float, h_over_dx: float, *, dx: float, s: float,
           p0: str):
    if dim not in (2, 3):
        raise ValueError(f"dim={dim} not allowed; allowed: 2 or 3")
    if not rc_over_dx > 1.0:
        raise ValueError(f"rc_over_dx={rc_over_dx} not allowed; allowed: > 1")
    if not h_over_dx > 0.5:
        raise ValueError(f"h_over_dx={h_over_dx} not allowed; allowed: > 0.5")
    if p0 not in ("mean-field", "lattice"):
        raise ValueError(f"p0={p0!r} not allowed; allowed: 'mean-field' or 'lattice'")
    profile = get_profile(profile_name)
    rc, h = rc_over_dx * dx, h_over_dx * dx

    p_v_mf = virial_pressure(profile, dim, s, rc, dx)
    # stress of each potential per unit P0 (pressure part) / per s (pair part), on the lattice
    unit = _Lattice(profile, dim, rc, h, dx, s, 1.0)
    p_v_lattice = unit.pressure("pair")                        # lattice virial pressure of the pair force
    p_kernel = unit.pressure("pressure")                       # stress of φ_p per unit P0 (≈ 1)
    P0 = -p_v_mf if p0 == "mean-field" else -p_v_lattice / p_kernel
    if not P0 > 0:
        raise ValueError(f"profile {profile_name!r} is not cohesive here (P0 = {P0:g} ≤ 0)")
    lat = _Lattice(profile, dim, rc, h, dx, s, P0)

    return profile, lat, P0, p_v_mf, p_v_lattice, p_kernel


def shear_modulus_vs_angle(
    profile_name: str, dim: int, rc_over_dx: float, h_over_dx: float, angles_deg, *, p0: str = "mean-field"
) -> np.ndarray:
    """G_total/P0 (analytic) of the simple shear turned by each angle about z (0°: "xy", 45°: "45")."""
    _, lat, P0, *_ = _setup(profile_name, dim, rc_over_dx, h_over_dx, dx=1.0, s=1.0, p0=p0)
    return np.array([sum(lat.shear(part, float(a))["G"] for part in ("pair", "pressure")) / P0
                     for a in np.atleast_1d(angles_deg)])


def shear_modulus(
    profile_name: str,
    dim: int,
    rc_over_dx: float,
    h_over_dx: float,
    *,
    R_over_dx: float = 20.0,
    kappa: float = 1.0,
    dx: float = 1.0,
    s: float = 1.0,
    p0: str = "mean-field",
    delta: float = 1e-6,
) -> dict:
    """Affine shear modulus of the resting lattice for one profile; every modulus in units of P0.

    Returns a JSON-serialisable dict: ``G_pair_over_P0``, ``G_pressure_over_P0``, ``G_total_over_P0`` for the
    softer orientation (``orientation``), ``orientations`` with both ("xy", "45") and their finite-difference
    twins (``fd_*``), ``G_total_over_capillary`` = G/(σ/R), the virial pressures, the bulk-modulus analogue
    ``K_*_over_P0`` and ``fd_rel_err`` (max relative FD–analytic mismatch). ``dx`` and ``s`` only set the
    physical scale: every ratio returned is independent of them.
    """
    profile, lat, P0, p_v_mf, p_v_lattice, p_kernel = _setup(
        profile_name, dim, rc_over_dx, h_over_dx, dx=dx, s=s, p0=p0
    )
    rc = rc_over_dx * dx

    orientations = {}
    for o in ("xy", "45"):
        res = {}
        for part in ("pair", "pressure"):
            an = lat.shear(part, o)
            fd = 2.0 * lat.second_difference(part, delta, o) - lat.second_difference(part, 2.0 * delta, o)
            res[part] = {k: v / P0 for k, v in an.items()} | {"fd": fd / P0}
        tot = res["pair"]["G"] + res["pressure"]["G"]
        tot_fd = res["pair"]["fd"] + res["pressure"]["fd"]
        orientations[o] = {
            "G_pair_over_P0": res["pair"]["G"],
            "G_pressure_over_P0": res["pressure"]["G"],
            "G_total_over_P0": tot,
            "born_pair_over_P0": res["pair"]["born"],
            "prestress_pair_over_P0": res["pair"]["prestress"],
            "born_pressure_over_P0": res["pressure"]["born"],
            "prestress_pressure_over_P0": res["pressure"]["prestress"],
            "G_cutoff_shell_over_P0": res["pair"]["cutoff_shell"],
            "fd_G_pair_over_P0": res["pair"]["fd"],
            "fd_G_pressure_over_P0": res["pressure"]["fd"],
            "fd_G_total_over_P0": tot_fd,
        }
    soft = min(orientations, key=lambda o: orientations[o]["G_total_over_P0"])
    chosen = orientations[soft]

    def rel(fd_, an_):  # relative, floored at 1e-3 P0: some totals cancel to ≈ 0 (smooth well at r_c = 2h)
        return abs(fd_ - an_) / max(abs(an_), 1e-3)

    fd_err = max(
        rel(orientations[o][f"fd_G_{p}_over_P0"], orientations[o][f"G_{p}_over_P0"])
        for o in orientations for p in ("pair", "pressure", "total")
    )
    sigma = kappa * mean_field_sigma(profile, dim, s, rc, dx)
    capillary_stress = sigma / (R_over_dx * dx)
    K_pair, K_pressure = lat.bulk_modulus("pair") / P0, lat.bulk_modulus("pressure") / P0
    n_shell = int(np.count_nonzero(lat.on_cutoff))
    return {
        "profile": profile_name,
        "dim": dim,
        "rc_over_dx": float(rc_over_dx),
        "h_over_dx": float(h_over_dx),
        "R_over_dx": float(R_over_dx),
        "kappa": float(kappa),
        "p0_model": p0,
        "P0_over_sigma_rc": P0 / (sigma / rc),
        "P_v_mean_field_over_P0": p_v_mf / P0,
        "P_v_lattice_over_P0": p_v_lattice / P0,
        "P_pressure_lattice_over_P0": p_kernel,                # stress of φ_p per unit P0 (1 if consistent)
        "residual_stress_over_P0": (p_v_lattice + P0 * p_kernel) / P0,  # total lattice pressure / P0
        "orientation": soft,
        "G_pair_over_P0": chosen["G_pair_over_P0"],
        "G_pressure_over_P0": chosen["G_pressure_over_P0"],
        "G_total_over_P0": chosen["G_total_over_P0"],
        "G_total_over_capillary": chosen["G_total_over_P0"] * P0 / capillary_stress,
        "G_45_over_capillary": orientations["45"]["G_total_over_P0"] * P0 / capillary_stress,
        "stable": bool(chosen["G_total_over_P0"] > 0.0),       # G < 0: the lattice itself is unstable
        "K_pair_over_P0": K_pair,
        "K_pressure_over_P0": K_pressure,
        "K_total_over_P0": K_pair + K_pressure,
        "cutoff_shell_pairs": n_shell,
        "fd_delta": delta,
        "fd_rel_err": fd_err,
        "orientations": orientations,
    }


# ------------------------------------------------------------------------------------------------------
# command line
# ------------------------------------------------------------------------------------------------------
TABLE_2D = [(p, rc, h) for p in ("cosine", "smooth") for rc in (3, 4, 5, 6, 8) for h in (1.3, 1.5, 2.0)]
TABLE_3D = [("cosine", 4, 1.3), ("cosine", 4, 1.5), ("cosine", 8, 1.3),
            ("smooth", 5, 1.5), ("smooth", 6, 2.0), ("smooth", 8, 2.0)]

_COLUMNS = [  # (header, width, formatter of one result)
    ("profile", 7, lambda r: f"{r['profile']:<7}"),
    ("d", 1, lambda r: f"{r['dim']}"),
    ("rc/dx", 5, lambda r: f"{r['rc_over_dx']:g}"),
    ("h/dx", 4, lambda r: f"{r['h_over_dx']:g}"),
    ("P0/(σ/rc)", 9, lambda r: f"{r['P0_over_sigma_rc']:.3f}"),
    ("G_pair", 8, lambda r: f"{r['G_pair_over_P0']:.4f}"),
    ("G_pres", 8, lambda r: f"{r['G_pressure_over_P0']:.4f}"),
    ("G_tot", 8, lambda r: f"{r['G_total_over_P0']:.4f}"),
    ("or", 3, lambda r: r["orientation"]),
    ("G_xy", 8, lambda r: f"{r['orientations']['xy']['G_total_over_P0']:.4f}"),
    ("G_45", 8, lambda r: f"{r['orientations']['45']['G_total_over_P0']:.4f}"),
    ("G/(σ/R)", 8, lambda r: f"{r['G_total_over_capillary']:.2f}"),
    ("G45/(σ/R)", 9, lambda r: f"{r['G_45_over_capillary']:.2f}"),
    ("K/P0", 7, lambda r: f"{r['K_total_over_P0']:.3f}"),
    ("resid", 7, lambda r: f"{r['residual_stress_over_P0']:.3f}"),
    ("fd_err", 7, lambda r: f"{r['fd_rel_err']:.1e}"),
]
_HEADER = " ".join(f"{h:<{w}}" if i == 0 else f"{h:>{w}}" for i, (h, w, _) in enumerate(_COLUMNS))


def _row(r: dict) -> str:
    cells = []
    for i, (_, w, fmt) in enumerate(_COLUMNS):
        cells.append(f"{fmt(r):<{w}}" if i == 0 else f"{fmt(r):>{w}}")
    return " ".join(cells)


def table(R_over_dx: float = 20.0, p0: str = "mean-field") -> list[dict]:
    return [shear_modulus(p, d, rc, h, R_over_dx=R_over_dx, p0=p0)
            for d, rows in ((2, TABLE_2D), (3, TABLE_3D)) for p, rc, h in rows]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--profile", default="cosine", help="pairwise profile in taichi_isph.capillary")
    ap.add_argument("--dim", type=int, default=2, choices=(2, 3))
    ap.add_argument("--rc", type=float, default=4.0, help="cutoff r_c / dx")
    ap.add_argument("--h", type=float, default=1.3, help="smoothing length h / dx")
    ap.add_argument("--R", type=float, default=20.0, help="drop radius R / dx for G/(σ/R)")
    ap.add_argument("--kappa", type=float, default=1.0, help="σ_eff/σ_mf calibration factor")
    ap.add_argument("--p0", default="mean-field", choices=("mean-field", "lattice"),
                    help="bulk pressure: −P_v mean-field, or the P0 that zeroes the lattice stress")
    ap.add_argument("--table", action="store_true", help="print the table over profiles, r_c, h")
    ap.add_argument("--json", type=Path, help="write the result(s) as JSON")
    args = ap.parse_args(argv)

    if args.table:
        results = table(args.R, args.p0)
        print(f"Affine shear modulus (1/V)∂²e/∂γ² in units of P0 = −P_v ({args.p0}); "
              f"G/(σ/R) at R = {args.R:g} dx, κ = 1; 'or' = softer orientation; "
              "resid = total lattice pressure / P0; fd_err = max rel. FD–analytic mismatch")
        print(_HEADER)
        for r in results:
            print(_row(r))
        out: object = results
    else:
        r = shear_modulus(args.profile, args.dim, args.rc, args.h, R_over_dx=args.R, kappa=args.kappa,
                          p0=args.p0)
        print(_HEADER)
        print(_row(r))
        for o, v in r["orientations"].items():
            print(f"  {o:>2}: G_pair {v['G_pair_over_P0']:+.5f} (Born {v['born_pair_over_P0']:+.5f}, "
                  f"pre-stress {v['prestress_pair_over_P0']:+.5f}, cutoff shell "
                  f"{v['G_cutoff_shell_over_P0']:+.5f})  G_pressure {v['G_pressure_over_P0']:+.5f} "
                  f"(Born {v['born_pressure_over_P0']:+.5f}, "
                  f"pre-stress {v['prestress_pressure_over_P0']:+.5f})  "
                  f"FD total {v['fd_G_total_over_P0']:+.6f}")
        out = r
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
