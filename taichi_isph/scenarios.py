"""Canonical set-ups shared by the tests, the profile comparison and the benchmarks.

Each builder returns a ready ``Simulation`` (Taichi must be initialised). Lengths are in units of dx
where the name says so; everything else is SI. Defaults: water-like liquid (ρ = 1000 kg/m³,
σ = 0.072 N/m), dx = 10 μm, no gravity.
"""

import math

import numpy as np

from . import geometry
from .calibration import drop_params
from .params import SimParams
from .particles import LIQUID, WALL


def capillary_time(rho: float, sigma: float, radius: float) -> float:
    """t_cap = √(ρ R³/σ), the time scale of capillary motion of a drop of radius R."""
    return math.sqrt(rho * radius**3 / sigma)


def rayleigh_period(dim: int, rho: float, sigma: float, radius: float) -> float:
    """Mode-2 period of an inviscid drop: ω² = 6σ/(ρR³) (2D), 8σ/(ρR³) (3D) (physics.md §8)."""
    return 2.0 * math.pi / math.sqrt((6.0 if dim == 2 else 8.0) * sigma / (rho * radius**3))


def free_drop(dim: int = 2, radius_dx: float = 20.0, shape: str = "ball", eps: float = 0.0, dx: float = 1e-5,
              **param_kw):
    """A free drop, no gravity: ``ball`` (disc/sphere), ``ellipse`` (semi-axes R(1+ε), R/(1+ε)) or
    ``square`` (side 2R)."""
    from .simulation import Simulation

    R = radius_dx * dx
    params = drop_params(dim, R * (1.0 + eps) * (1.5 if shape == "square" else 1.0), dx, **param_kw)
    centre = np.asarray(params.domain_hi) / 2.0
    if shape == "ball":
        x = geometry.ball(centre, R, dx)
    elif shape == "ellipse":
        axes = [R * (1.0 + eps)] + [R / (1.0 + eps)] * (dim - 1)
        x = geometry.ellipsoid(centre, axes, dx)
    elif shape == "square":
        x = geometry.lattice_box(centre - R, centre + R, dx)
    else:
        raise ValueError(f"shape={shape!r} not allowed; allowed: 'ball', 'ellipse', 'square'")
    return Simulation(params, x, np.full(len(x), LIQUID, np.int32))


def wall_layers(params: SimParams) -> int:
    """Solid thickness in layers: ≥ r_c and ≥ the kernel support 2h (physics.md §3, §6)."""
    return int(math.ceil(max(params.rc, 2.0 * params.h) / params.dx - 1e-9))


def sessile_drop(theta_deg: float, radius_dx: float = 20.0, start_theta_deg: float = 90.0, dx: float = 1e-5,
                 dim: int = 2, **param_kw):
    """A cap of contact angle ``start_theta_deg`` (90: half-disc/hemisphere) of radius R on a flat wall
    at y = 0 (substrate level), periodic along the wall. Returns (sim, substrate_level)."""
    from .simulation import Simulation

    R = radius_dx * dx
    area = geometry.cap_area(R, 90.0, dim)  # the drop has the volume of a hemisphere of radius R
    R_start = geometry.cap_radius_for_area(area, start_theta_deg, dim)
    R_end = geometry.cap_radius_for_area(area, theta_deg, dim)

    def extent(r, th):  # horizontal half-extent of a cap
        return r * math.sin(math.radians(th)) if th <= 90.0 else r

    half = 1.2 * max(extent(R_start, start_theta_deg), extent(R_end, theta_deg)) + 10 * dx
    width = 2.0 * math.ceil(half / dx) * dx
    base = dict(dim=dim, dx=dx, sigma=0.072, mu=1e-3, theta_deg=theta_deg, gravity=(0.0,) * dim)
    base.update(param_kw)
    probe = SimParams(**{**base, "domain_lo": (0.0,) * dim, "domain_hi": (1.0,) * dim, "periodic": (False,) * dim})
    layers = wall_layers(probe)
    height = R_start * 2.2 + 10 * dx
    lo = (0.0,) * (dim - 1)
    hi = (width,) * (dim - 1)
    base.update(domain_lo=lo[:1] + (-(layers + 1) * dx,) + lo[1:], domain_hi=hi[:1] + (height,) + hi[1:],
                periodic=(True, False) + (True,) * (dim - 2))
    params = SimParams(**base)
    centre = np.array([width / 2, 0.0] + [width / 2] * (dim - 2))
    liquid = geometry.cap(centre, R_start, start_theta_deg, dx, up_axis=1)
    wall_hi = np.array([width, 0.0] + [width] * (dim - 2))
    wall_lo = np.array([0.0, -layers * dx] + [0.0] * (dim - 2))
    wall = geometry.lattice_box(wall_lo, wall_hi, dx)
    x = np.vstack([liquid, wall])
    kind = np.r_[np.full(len(liquid), LIQUID), np.full(len(wall), WALL)].astype(np.int32)
    return Simulation(params, x, kind), 0.0


def plate_bridge(theta_deg: float, gap_dx: int = 20, length_dx: int | None = None, dx: float = 1e-5, dim: int = 2,
                 depth_dx: int = 14, **param_kw):
    """A liquid bridge between two plates ``gap_dx`` apart (normal to y), periodic along them, no gravity: a
    rectangle of ``length_dx`` (default 2 gap + 20) along x × gap that relaxes to two menisci meeting both plates at
    the wall's angle. Unlike a sessile drop it cannot leave a hydrophobic wall, and its free surface has no apex far
    from the walls. In 3D the bridge is ``depth_dx`` deep along z and periodic there (14 dx > 2 r_c: no particle meets
    its own image), so its contact lines are straight and its menisci cylinders, read from (x, y) by
    ``observers.contact_angle_bridge`` as in 2D. Returns (sim, (plate_lo, plate_hi))."""
    from .simulation import Simulation

    if dim not in (2, 3):
        raise ValueError(f"dim={dim} not allowed; allowed: 2 or 3")
    gap = gap_dx * dx
    length = (length_dx or 2 * gap_dx + 20) * dx
    base = dict(dim=dim, dx=dx, sigma=0.072, mu=0.005, theta_deg=theta_deg, gravity=(0.0,) * dim)
    base.update(param_kw)
    probe = SimParams(**{**base, "domain_lo": (0.0,) * dim, "domain_hi": (1.0,) * dim, "periodic": (False,) * dim})
    layers = wall_layers(probe)
    width = length + 2.0 * math.ceil((probe.rc + 10 * dx) / dx) * dx
    z0, z1 = (0.0,) * (dim - 2), (depth_dx * dx,) * (dim - 2)  # the periodic depth (3D only)
    params = SimParams(**{**base, "domain_lo": (0.0, -(layers + 1) * dx) + z0,
                          "domain_hi": (width, gap + (layers + 1) * dx) + z1,
                          "periodic": (True, False) + (True,) * (dim - 2)})
    liquid = geometry.lattice_box((0.5 * (width - length), 0.0) + z0, (0.5 * (width + length), gap) + z1, dx)
    walls = np.vstack([geometry.lattice_box((0.0, -layers * dx) + z0, (width, 0.0) + z1, dx),
                       geometry.lattice_box((0.0, gap) + z0, (width, gap + layers * dx) + z1, dx)])
    x = np.vstack([liquid, walls])
    kind = np.r_[np.full(len(liquid), LIQUID), np.full(len(walls), WALL)].astype(np.int32)
    return Simulation(params, x, kind), plate_bridge_plates(gap_dx, dx)


def plate_bridge_plates(gap_dx: int, dx: float) -> tuple[float, float]:
    """The y of the two plates' liquid-facing surfaces in :func:`plate_bridge` [m] (e.g. for a run resumed from a
    checkpoint)."""
    return 0.0, gap_dx * dx


def tank(width_dx: int, depth_dx: int, dx: float = 1e-4, gravity: float = 9.81, sigma: float = 0.0,
         height_dx: int | None = None, **param_kw):
    """A 2D liquid column of ``depth_dx`` layers in a walled tank (floor and side walls) under gravity."""
    from .simulation import Simulation

    base = dict(dim=2, dx=dx, sigma=sigma, mu=1e-3, gravity=(0.0, -gravity), theta_deg=90.0)
    base.update(param_kw)
    layers = wall_layers(SimParams(**base))
    W, D = width_dx * dx, depth_dx * dx
    H = (height_dx or int(depth_dx * 1.5)) * dx
    base.update(domain_lo=(-(layers + 1) * dx, -(layers + 1) * dx), domain_hi=(W + (layers + 1) * dx, H),
                periodic=(False, False))
    params = SimParams(**base)
    liquid = geometry.lattice_box((0.0, 0.0), (W, D), dx)
    walls = geometry.box_walls((0.0, 0.0), (W, H), dx, layers, sides=("-x", "+x", "-y"))
    x = np.vstack([liquid, walls])
    kind = np.r_[np.full(len(liquid), LIQUID), np.full(len(walls), WALL)].astype(np.int32)
    return Simulation(params, x, kind)


def immersed_grain(density: float, radius_dx: int = 9, width_dx: int = 40, depth_dx: int = 40,
                   centre_dx: tuple[int, int] | None = None, dx: float = 1e-4, gravity: float = 9.81,
                   sigma: float = 0.0, rigid_kw: dict | None = None, **param_kw):
    """A free rigid disc of solid ``density`` [kg/m³] and radius ``radius_dx`` immersed in the 2D tank of
    :func:`tank` (centre default: mid-width, mid-depth). The centre sits on a lattice corner, so the grain's
    centre-aligned shell continues the liquid lattice and exactly the liquid points inside the disc are
    removed. The pressure starts hydrostatic, p = ρ g (D − y), liquid and grain alike. ``rigid_kw`` are
    keyword arguments of rigid.RigidBodies. Returns the Simulation; the grain is ``sim.bodies``."""
    from .rigid import Grain, RigidBodies
    from .simulation import Simulation

    base = dict(dim=2, dx=dx, sigma=sigma, mu=1e-3, gravity=(0.0, -gravity), theta_deg=90.0)
    base.update(param_kw)
    layers = wall_layers(SimParams(**base))
    W, D = width_dx * dx, depth_dx * dx
    H = int(depth_dx * 1.5) * dx
    base.update(domain_lo=(-(layers + 1) * dx, -(layers + 1) * dx), domain_hi=(W + (layers + 1) * dx, H),
                periodic=(False, False))
    params = SimParams(**base)
    cx, cy = centre_dx if centre_dx is not None else (width_dx // 2, depth_dx // 2)
    centre, R = np.array([cx * dx, cy * dx]), radius_dx * dx
    if not (R < centre[0] < W - R and R < centre[1] < D - R):
        raise ValueError(f"grain at centre_dx={(cx, cy)} with radius_dx={radius_dx} not inside the liquid; "
                         f"allowed: radius_dx < centre < tank size - radius_dx")
    bodies = RigidBodies([Grain(tuple(centre), R, density)], **(rigid_kw or {}))
    xb, kb, bb = bodies.particles(params)
    liquid = geometry.lattice_box((0.0, 0.0), (W, D), dx)
    liquid = liquid[np.linalg.norm(liquid - centre, axis=1) >= R]
    walls = geometry.box_walls((0.0, 0.0), (W, H), dx, layers, sides=("-x", "+x", "-y"))
    x = np.vstack([liquid, walls, xb])
    kind = np.r_[np.full(len(liquid), LIQUID), np.full(len(walls), WALL), kb].astype(np.int32)
    body = np.r_[np.full(len(liquid) + len(walls), -1), bb].astype(np.int32)
    p = params.rho0 * gravity * np.maximum(D - x[:, 1], 0.0)
    p[kind == WALL] = 0.0
    return Simulation(params, x, kind, body=body, p=p, bodies=bodies)
