"""Validated, frozen parameters of a simulation (SI units throughout)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields


def _check(name: str, value, ok: bool, allowed: str) -> None:
    if not ok:
        raise ValueError(f"parameter {name}={value!r} not allowed; allowed: {allowed}")


@dataclass(frozen=True)
class SimParams:
    """Physical and numerical parameters. Every field is checked in ``__post_init__``."""

    dim: int = 2                              # 2 or 3
    dx: float = 1.0e-5                        # initial particle spacing [m]
    rho0: float = 1000.0                      # liquid (and wall-particle) density [kg/m³]
    mu: float = 1.0e-3                        # dynamic viscosity [Pa s]
    sigma: float = 0.072                      # surface tension [N/m]
    theta_deg: float = 90.0                   # static contact angle on walls [deg], Young (eq. 6)
    gravity: tuple[float, ...] = (0.0, 0.0)   # body acceleration [m/s²]
    profile: str = "smooth"                   # pairwise profile: "smooth" or "cosine" (capillary.py)
    h_over_dx: float | None = None            # smoothing length h/dx (None: the profile's recommendation)
    rc_over_dx: float | None = None           # pairwise cutoff r_c/dx (None: the profile's recommendation)
    wetting: str = "calibrated"               # s_sl from the measured θ(β) map where one exists, else eq. 6; or "young"
    #   (the maps are measured on fixed WALL particles: grains, BODY, carry another wall pressure, so no map is theirs)
    adhesion_ratio: float | None = None       # β = s_sl/s_ll set directly (overrides theta_deg; calibration)
    wall_pressure: str = "solved"             # WALL pressure: "solved" with the liquid (share of its neighbours'),
    #   or "local" (each pair takes the liquid particle's own: no force along a flat wall; pressure.py); each has
    #   its own θ(β) map (tools/calibrate_wetting.py)
    viscosity: str = "morris"                 # "morris" (paper eq. 2) or "monaghan" (central: conserves L)
    wall_slip: str = "no_slip"                # fixed walls (WALL): "no_slip" or "free" (no viscous force; viscosity.py)
    kappa: float | None = None                # σ_eff/σ_mf; None: the measured table in capillary.py
    domain_lo: tuple[float, ...] = (0.0, 0.0)  # cell-grid box [m]; periodic axes wrap on it
    domain_hi: tuple[float, ...] = (1.0e-3, 1.0e-3)
    periodic: tuple[bool, ...] = (False, False)
    cg_tol: float = 1.0e-4                    # relative residual ‖b − Ap‖/‖b‖ of the pressure solve (bench/README.md)
    cg_max_iter: int = 500
    cg_serial_entries: int = 500_000          # PPE solved in one serial kernel up to this many neighbour entries (CPU)
    cg_preconditioner: str = "auto"           # above cg_serial_entries: "multigrid" (multigrid.py), "jacobi", or "auto"
    ppe_coefficients: str = "stored"          # B_ij "stored" per step, "stored_f32" (in single precision: −1.2 KB per
    #   particle in 3D), or "on_the_fly" (recomputed in every CG product: −2.5 KB per particle in 3D)
    density_relax: float = 0.15               # compression-only density-invariance weight α (physics.md §4); 0.15, not
    #   0.05: at 0.05 a 2D bridge 110 dx long on a β = 0.097 wall grew a pressure mode ×1.9 per step (0.08 marginal,
    #   0.1 stable; docs/measurements.md, a fixed instability); static drops do not feel it (same centre pressure
    #   to 0.1 Pa)
    cfl: float = 0.25                         # Δt ≤ cfl h/|u|max
    dt_safety: float = 1.0                    # multiplies every Δt limit (1: the limits as derived)
    dt_max: float = math.inf                  # optional hard cap on Δt [s]
    reorder_every: int = 20                   # sort the particles' storage by cell every this many steps (0: never)
    neighbour_capacity: int = 0               # kernel-support (r < 2h) list entries per particle, mean (0: estimate)
    capacity: int = 0                         # particle capacity (0: the initial count)
    extra: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        _check("dim", self.dim, self.dim in (2, 3), "2 or 3")
        _check("dx", self.dx, self.dx > 0 and math.isfinite(self.dx), "dx > 0 m")
        _check("rho0", self.rho0, self.rho0 > 0, "rho0 > 0 kg/m^3")
        _check("mu", self.mu, self.mu >= 0, "mu >= 0 Pa s")
        _check("sigma", self.sigma, self.sigma >= 0, "sigma >= 0 N/m")
        _check("theta_deg", self.theta_deg, 0.0 < self.theta_deg < 180.0, "0 < theta_deg < 180")
        from .capillary import PROFILES

        _check("profile", self.profile, self.profile in PROFILES, f"one of {sorted(PROFILES)}")
        for name in ("gravity", "domain_lo", "domain_hi", "periodic"):
            v = getattr(self, name)
            _check(name, v, len(v) == self.dim, f"a tuple of length dim={self.dim}")
        for a in range(self.dim):
            _check("domain_hi", self.domain_hi, self.domain_hi[a] > self.domain_lo[a], "domain_hi > domain_lo")
        if self.h_over_dx is not None:
            _check("h_over_dx", self.h_over_dx, 1.0 <= self.h_over_dx <= 4.0, "1 <= h_over_dx <= 4")
        if self.rc_over_dx is not None:
            _check("rc_over_dx", self.rc_over_dx, 1.5 <= self.rc_over_dx <= 12.0, "1.5 <= rc_over_dx <= 12")
        if self.kappa is not None:
            _check("kappa", self.kappa, 0.0 < self.kappa <= 2.0, "0 < kappa <= 2")
        _check("wetting", self.wetting, self.wetting in ("calibrated", "young"), "'calibrated' or 'young'")
        if self.adhesion_ratio is not None:
            _check("adhesion_ratio", self.adhesion_ratio, 0.0 <= self.adhesion_ratio <= 1.5,
                   "0 <= adhesion_ratio <= 1.5")
        _check("wall_pressure", self.wall_pressure, self.wall_pressure in ("solved", "local"), "'solved' or 'local'")
        _check("wall_slip", self.wall_slip, self.wall_slip in ("no_slip", "free"), "'no_slip' or 'free'")
        _check("viscosity", self.viscosity, self.viscosity in ("morris", "monaghan"), "'morris' or 'monaghan'")
        _check("cg_tol", self.cg_tol, 0 < self.cg_tol < 1, "0 < cg_tol < 1")
        _check("cg_max_iter", self.cg_max_iter, self.cg_max_iter >= 1, "cg_max_iter >= 1")
        _check("cg_serial_entries", self.cg_serial_entries, self.cg_serial_entries >= 0,
               "cg_serial_entries >= 0 (0: never serial)")
        _check("cg_preconditioner", self.cg_preconditioner, self.cg_preconditioner in ("auto", "jacobi", "multigrid"),
               "'auto', 'jacobi' or 'multigrid'")
        _check("ppe_coefficients", self.ppe_coefficients,
               self.ppe_coefficients in ("stored", "stored_f32", "on_the_fly"),
               "'stored', 'stored_f32' or 'on_the_fly'")
        _check("density_relax", self.density_relax, 0 <= self.density_relax <= 1, "0 <= density_relax <= 1")
        _check("cfl", self.cfl, 0 < self.cfl <= 0.5, "0 < cfl <= 0.5")
        _check("dt_safety", self.dt_safety, 0 < self.dt_safety <= 4.0, "0 < dt_safety <= 4")
        _check("dt_max", self.dt_max, self.dt_max > 0, "dt_max > 0 s")
        _check("neighbour_capacity", self.neighbour_capacity, self.neighbour_capacity >= 0,
               "neighbour_capacity >= 0 (0: estimated)")
        _check("reorder_every", self.reorder_every, isinstance(self.reorder_every, int) and self.reorder_every >= 0,
               "an integer >= 0 (0: never)")
        _check("capacity", self.capacity, self.capacity >= 0, "capacity >= 0 (0: the initial count)")

    # -- derived --------------------------------------------------------------------------------
    @property
    def h(self) -> float:
        from .capillary import get_profile

        r = self.h_over_dx if self.h_over_dx is not None else get_profile(self.profile).recommended_h_over_dx
        return r * self.dx

    @property
    def rc(self) -> float:
        from .capillary import get_profile

        r = self.rc_over_dx if self.rc_over_dx is not None else get_profile(self.profile).recommended_rc_over_dx
        return r * self.dx

    @property
    def particle_volume(self) -> float:
        return self.dx**self.dim

    @property
    def mass(self) -> float:
        return self.rho0 * self.particle_volume

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in fields(cls) if f.name != "extra"]

    @classmethod
    def from_dict(cls, d: dict) -> SimParams:
        unknown = sorted(set(d) - set(cls.field_names()))
        if unknown:
            raise ValueError(f"unknown parameter(s) {unknown}; allowed: {cls.field_names()}")
        d = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        return cls(**d)

    def replace(self, **changes) -> SimParams:
        unknown = sorted(set(changes) - set(self.field_names()))
        if unknown:
            raise ValueError(f"unknown parameter(s) {unknown}; allowed: {self.field_names()}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.field_names()}
