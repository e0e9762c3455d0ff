"""Pairwise-force capillarity (Tartakovsky & Meakin 2005, Phys. Rev. E 72, 026301; Nair & Pöschel 2017).

Every pair of particles closer than the cutoff r_c feels a central force

    F_ij = s_ij f(r_ij / r_c) r_ij / r_ij            (paper eq. 3; positive = repulsive)

with a strength s_ll between two liquid particles and s_sl between a liquid and a solid particle
(solid–solid pairs feel none). The profile f is a model choice (physics.md §3, §10–11):

* ``cosine``  f(q) = cos(3πq/2), the paper's eq. 3 (repulsive for q < 1/3). Its force has a kink at the
  cutoff (f'(1) ≠ 0), which makes the resting particle liquid an elastic solid.
* ``smooth``  f(q) = −q(1−q)³, an attractive well with f = f' = 0 at the cutoff (C² at r_c).

Calibration. The mean-field (Kirkwood–Buff) surface tension of a sharp interface of a uniform
particle liquid of number density n = dx^−d (physics.md §3, paper eqs. 4–5) is

    3D:  σ_mf = −(π n² / 8) ∫₀^{r_c} r⁴ F(r) dr       2D:  σ_mf = −(n² / 3) ∫₀^{r_c} r³ F(r) dr

and its virial (mechanical) bulk pressure is P_v = (n² S_d / 2d) ∫₀^{r_c} r^d F(r) dr, S_2 = 2π, S_3 = 4π.
In ISPH the symmetric pressure gradient acting on the ≈ −P_v bulk pressure lowers the effective σ
(physics.md §11), so the engine multiplies σ_mf by a *measured* factor κ = σ_eff/σ_mf from Laplace fits,
stored in ``CALIBRATION`` below with the command that reproduces it. The adhesion follows Young's law
(paper eq. 6): cos θ = (−s_ll + 2 s_sl)/s_ll  ⇒  s_sl = s_ll (1 + cos θ)/2.
"""

import math
from dataclasses import dataclass

import numpy as np
import taichi as ti
from scipy.integrate import quad

from .particles import LIQUID, WALL

Q_MIN = 1e-9  # r/r_c below which the pair force's f(q)/q is held at its value (F → 0 as r_ij → 0)

_SPHERE_AREA = {2: 2.0 * math.pi, 3: 4.0 * math.pi}


@ti.data_oriented
class CosineProfile:
    """f(q) = cos(3πq/2): Tartakovsky & Meakin (2005), Nair & Pöschel (2017) eq. 3."""

    name = "cosine"
    recommended_rc_over_dx = 4.0
    recommended_h_over_dx = 1.5

    @staticmethod
    def shape(q):
        q = np.asarray(q, dtype=float)
        return np.where(q <= 1.0, np.cos(1.5 * np.pi * q), 0.0)

    @staticmethod
    @ti.func
    def shape_over_q_ti(q):
        """f(q)/q: F_ij = s f(q)/q · r_ij/r_c."""
        return ti.cos(1.5 * math.pi * q) / q


@ti.data_oriented
class SmoothWellProfile:
    """f(q) = −q(1−q)³: attractive well with f = f' = 0 at the cutoff (physics.md §3, §11)."""

    name = "smooth"
    recommended_rc_over_dx = 6.0
    recommended_h_over_dx = 2.0

    @staticmethod
    def shape(q):
        q = np.asarray(q, dtype=float)
        return np.where(q <= 1.0, -q * (1.0 - q) ** 3, 0.0)

    @staticmethod
    @ti.func
    def shape_over_q_ti(q):
        """f(q)/q = −(1−q)³: F_ij = s f(q)/q · r_ij/r_c, no division per pair."""
        return -((1.0 - q) ** 3)


PROFILES = {p.name: p for p in (CosineProfile, SmoothWellProfile)}


def get_profile(name: str):
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"capillary profile {name!r} unknown; allowed: {sorted(PROFILES)}") from None


def _moment(profile, k: int) -> float:
    """∫₀¹ q^k f(q) dq."""
    return quad(lambda q: q**k * float(profile.shape(q)), 0.0, 1.0, limit=200)[0]


def mean_field_sigma(profile, dim: int, s: float, rc: float, dx: float) -> float:
    """σ_mf for strength s (physics.md §3). 3D: s in N, σ in N/m. 2D: s and σ per unit depth (N/m)."""
    if dim == 3:
        return -(math.pi / 8.0) * s * rc**5 * _moment(profile, 4) / dx**6
    if dim == 2:
        return -(1.0 / 3.0) * s * rc**4 * _moment(profile, 3) / dx**4
    raise ValueError(f"dim={dim} not allowed; allowed: 2 or 3")


def virial_pressure(profile, dim: int, s: float, rc: float, dx: float) -> float:
    """Mean-field mechanical pressure of the pairwise force in a uniform bulk (negative: cohesive)."""
    n = dx ** (-dim)
    return n**2 * _SPHERE_AREA[dim] / (2 * dim) * s * rc ** (dim + 1) * _moment(profile, dim)


# Measured σ_eff/σ_mf per (profile, dim, r_c/dx, h/dx): Laplace slope of the static-drop centre pressure
# against curvature (tools/calibrate_sigma.py). Keys absent here fall back to 1.0 with a warning flag.
def _load_calibration():
    from .calibration import load_table, load_wetting

    return load_table(), load_wetting()


CALIBRATION, WETTING = _load_calibration()


def wetting_ratio(profile_name: str, dim: int, rc_over_dx: float, h_over_dx: float, theta_deg: float,
                  mode: str = "calibrated", wall_pressure: str = "solved") -> tuple[float, bool]:
    """β = s_sl/s_ll for a contact angle θ: with mode="calibrated" (the default) the measured map θ(β) of
    the profile and dimension (monotone interpolation in cos θ, tools/calibrate_wetting.py), Young's eq. 6
    where no map exists (the cosine profile) or with mode="young". Returns (β, from_map).

    Why a map (physics.md §11): eq. 6 is off by −5° at 30° to +35° at 150° in this model (plate bridges with
    the walls' pressure share of pressure.py, 2026-12-18; with the earlier pairwise-acceleration extrapolation a
    30° wall read ≈ 47°: docs/measurements.md). The map is measured on liquid bridges between two plates 30 dx
    apart in 2D and in 3D 30 dx apart for β ≥ 0.86, 20 dx below (periodic along the plates, straight contact
    lines; ``tools/calibrate_wetting.gap_3d``), a geometry no validation case uses; 3D has its own map because
    its pair sums make the same β wet more. Each wall pressure (``SimParams.wall_pressure``) has its own map; the
    maps are measured on fixed walls (WALL), not on grains (BODY), whose shells carry another wall pressure."""
    pts = WETTING.get((profile_name, dim, round(rc_over_dx, 3), round(h_over_dx, 3), wall_pressure))
    if mode == "young" or not pts:
        return (1.0 + math.cos(math.radians(theta_deg))) / 2.0, False
    beta = np.array([p[0] for p in pts])
    cos_m = np.cos(np.radians([p[1] for p in pts]))
    order = np.argsort(cos_m)
    cos_m, beta = cos_m[order], beta[order]
    c = math.cos(math.radians(theta_deg))
    if not (cos_m[0] <= c <= cos_m[-1]) or np.any(np.diff(beta) <= 0):
        lo, hi = np.degrees(np.arccos(cos_m[-1])), np.degrees(np.arccos(cos_m[0]))
        raise ValueError(f"contact angle theta={theta_deg} deg outside the measured wetting map of profile "
                         f"{profile_name!r} in {dim}D with wall_pressure={wall_pressure!r}; allowed: "
                         f"{lo:.1f} <= theta <= {hi:.1f} deg (or wetting='young')")
    return float(np.interp(c, cos_m, beta)), True


def calibration_factor(profile_name: str, dim: int, rc_over_dx: float, h_over_dx: float) -> float | None:
    return CALIBRATION.get((profile_name, dim, round(rc_over_dx, 3), round(h_over_dx, 3)))


@dataclass(frozen=True)
class PairStrengths:
    """Strengths s_ll, s_sl that give surface tension σ and contact angle θ (paper eqs. 5–6)."""

    s_ll: float
    s_sl: float
    kappa: float  # σ_eff/σ_mf used (1.0 if uncalibrated)
    calibrated: bool
    wetting_calibrated: bool = False

    @property
    def active(self) -> bool:
        """False with s_ll = s_sl = 0 (no surface tension): the force is zero and needs no walk."""
        return not (self.s_ll == 0.0 and self.s_sl == 0.0)

    @classmethod
    def from_sigma_theta(
        cls, profile, dim: int, sigma: float, theta_deg: float, rc: float, h: float, dx: float,
        kappa: float | None = None, wetting: str = "calibrated", adhesion_ratio: float | None = None,
        wall_pressure: str = "solved",
    ) -> "PairStrengths":
        if sigma < 0:
            raise ValueError(f"surface tension sigma={sigma} not allowed; allowed: sigma >= 0 N/m")
        if not 0.0 < theta_deg < 180.0:
            raise ValueError(f"contact angle theta={theta_deg} deg not allowed; allowed: 0 < theta < 180 deg")
        calibrated = True
        if kappa is None:
            kappa = calibration_factor(profile.name, dim, rc / dx, h / dx)
            if kappa is None:
                kappa, calibrated = 1.0, False
        sigma_per_s = mean_field_sigma(profile, dim, 1.0, rc, dx) * kappa
        s_ll = sigma / sigma_per_s
        if adhesion_ratio is not None:
            beta, wet_cal = adhesion_ratio, False
        else:  # eq. 6, or its measured counterpart
            beta, wet_cal = wetting_ratio(profile.name, dim, rc / dx, h / dx, theta_deg, wetting, wall_pressure)
        return cls(s_ll=s_ll, s_sl=s_ll * beta, kappa=kappa, calibrated=calibrated, wetting_calibrated=wet_cal)


@ti.data_oriented
class PairwiseForce:
    """Acceleration of eq. 3 on every particle that moves: liquid–liquid pairs with s_ll, liquid–solid with s_sl.

    Computed for liquid *and* grain (BODY) particles, so that the force on a rigid body is the exact reaction
    of what it does to the liquid. Pairwise and antisymmetric: conserves linear and angular momentum. A fixed
    wall (WALL) gets a_pf = 0 without its sum: nothing reads the force on it (it is a momentum sink by design,
    and its pressure rows use the liquid's a_pf), and in the wetting cases it holds most of the particles.
    """

    def __init__(self, particles, neighbours, profile, rc: float, mass: float, strengths: PairStrengths):
        self.ps, self.nb, self.profile = particles, neighbours, profile
        self.rc, self.inv_rc, self.inv_m = rc, 1.0 / rc, 1.0 / mass
        self.s_ll = ti.field(float, ())
        self.s_sl = ti.field(float, ())
        self.kind_sorted = ti.field(ti.i32, particles.capacity)  # kinds in the walk's cell order (gather)
        self.set_strengths(strengths)

    def set_strengths(self, strengths: PairStrengths) -> None:
        self.strengths = strengths
        if self.active and self.nb.radius < self.rc * (1.0 - 1e-12):
            raise ValueError(
                f"pairwise strengths s_ll={strengths.s_ll:.3g}, s_sl={strengths.s_sl:.3g} on a neighbour walk of range "
                f"{self.nb.radius:.3g} m built without surface tension; allowed: zero strengths, or a Simulation "
                f"made with sigma > 0 (cells of r_c = {self.rc:.3g} m)")
        self.s_ll[None] = strengths.s_ll
        self.s_sl[None] = strengths.s_sl
        if not self.active:  # no walk will write a_pf: it stays 0 for the Simulation's step and the wall rows
            self.ps.a_pf.fill(0.0)

    @ti.func
    def _pair(self, ki, kj, r_ij, r2, s_ll, s_sl):
        """F_ij of eq. 3 between particles of kinds ki, kj at r_ij (r2 = |r_ij|²): s_ll between liquid particles,
        s_sl between liquid and solid, 0 solid–solid and beyond r_c; exactly 0 at r_ij = 0 (i itself: q is held
        ≥ Q_MIN, so f(q)/q stays finite), which spares the walk a self test (15 % of its pair loop, measured).
        Without branches (selects): the walk calls it for every candidate, and in a disordered packing a branch
        on the distance is mispredicted (neighbours.py, ``_lists``)."""
        s = ti.select(ki == LIQUID and kj == LIQUID, s_ll, s_sl)
        keep = (ki == LIQUID or kj == LIQUID) and r2 < self.rc * self.rc
        q = ti.min(ti.max(ti.sqrt(r2) * self.inv_rc, Q_MIN), 1.0)
        return ti.select(keep, s * self.profile.shape_over_q_ti(q) * self.inv_rc, 0.0) * r_ij  # eq. 3: s f(q) r_ij/r

    @property
    def active(self) -> bool:
        return self.strengths.active

    # -- the pair sum inside the neighbour walk (NeighbourList.build(x, n, pair=self)); the Simulation's
    # step adds a_pf to the acceleration in its predictor ------------------------------------------
    @property
    def range(self) -> float:
        return self.rc

    @ti.func
    def gather(self, order, n):
        """The kinds in the walk's cell order (``kind_sorted[s] = kind[order[s]]``): the pair loop's loads stay
        contiguous."""
        for s in range(n):
            self.kind_sorted[s] = self.ps.kind[order[s]]

    @ti.func
    def acts_on(self, i):
        """Whether particle i needs its pair sum: every kind but a fixed wall."""
        return self.ps.kind[i] != WALL

    @ti.func
    def is_source_row(self, i):
        """Whether particle i is a source (``is_source``): its row is summed and listed in full."""
        return self.ps.kind[i] == LIQUID

    @ti.func
    def is_source(self, s):
        """Whether the particle in cell-order slot s (``gather``) makes a solid row near it need its pair sum and
        kernel list: a liquid particle."""
        return self.kind_sorted[s] == LIQUID

    @ti.func
    def pair(self, i, s, r_ij, r2):
        """F_ij on particle i from the particle in cell-order slot s (``gather``); 0 beyond r_c and at r_ij = 0."""
        return self._pair(self.ps.kind[i], self.kind_sorted[s], r_ij, r2, self.s_ll[None], self.s_sl[None])

    @ti.func
    def store(self, i, f):
        self.ps.a_pf[i] = f * self.inv_m

    # -- standalone ----------------------------------------------------------------------------------
    def add(self, n: int) -> None:
        """a_i += Σ_j s_ij f(r/r_c) r̂_ij / m;  a_pf_i = the same term alone, by its own walk of the cells
        (after a neighbour build without ``pair``). With s_ll = s_sl = 0 (no surface tension) the force is zero
        and the walk is skipped."""
        if not self.active:
            self.ps.a_pf.fill(0.0)
            return
        self._add(n)

    @ti.kernel
    def _add(self, n: ti.i32):
        x, kind = ti.static(self.ps.x, self.ps.kind)
        nb = self.nb
        s_ll, s_sl = self.s_ll[None], self.s_sl[None]
        for i in range(n):
            f = ti.Vector.zero(float, x.n)
            ci, fi = nb.locate(x[i])
            for c in range(nb.n_segments):  # r_c > 2h: the cells, not the kernel lists
                start, end = nb.segment(ci, fi, c, nb.radius)
                if not self.acts_on(i):
                    end = start
                for s in range(start, end):
                    j = nb.sorted[s]
                    r_ij = nb.disp(x[i], x[j])
                    if j != i:
                        f += self._pair(kind[i], kind[j], r_ij, r_ij.norm_sqr(), s_ll, s_sl)
            self.ps.a_pf[i] = f * self.inv_m
            self.ps.a[i] += f * self.inv_m
