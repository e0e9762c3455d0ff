"""Free rigid grains: force and torque from the liquid, Newton–Euler, DEM contact (physics.md §7).

A grain is an analytic disc (2D) / sphere (3D) of radius R and solid density ρ_s, represented in the
liquid by BODY particles (a shell ≥ max(r_c, 2h) thick, :func:`geometry.spherical_shell`, or only a cap
of it where the liquid can reach). The shell particles carry the *liquid's* particle mass m for the SPH
sums; the grain's dynamics use its own mass and moment of inertia,

    M = ρ_s π R²,  I = M R²/2  (2D, per unit depth: a cylinder)      M = ρ_s 4πR³/3,  I = 2 M R²/5  (3D).

Coupling (physics.md §7). On every body particle k the pairwise (eq. 3), viscous and pressure-gradient
accelerations are computed from its *liquid* neighbours only, and each is the exact pairwise reaction of
what the particle does to the liquid (capillary.py, viscosity.py, pressure.py: ``a_body``). So

    F_B = Σ_{k∈B} m (a_k^pf + a_k^visc + a_k^p) + M g,      T_B = Σ_{k∈B} (x_k − x_B) × m (a_k^pf + a_k^visc + a_k^p),

and with g = 0 the total linear momentum of liquid + grains is conserved to round-off (angular momentum
too with a central viscosity, ``viscosity="monaghan"``: Morris's form is not central).

Time integration, in the same step as the liquid (after the pressure correction, before the advection):
a kick with the liquid force, gravity and torque, U ← U + Δt F_B/M, ω ← ω + Δt I⁻¹T_B (isotropic I:
discs and spheres, so there is no gyroscopic term), then the DEM contacts sub-cycled with symplectic Euler
(kick–drift) over n_sub = ⌈steps_per_contact · Δt / t_c⌉ sub-steps, t_c = π√(m*/k) the shortest contact
time, and the orientation advanced by ω Δt (2D: an angle; 3D: a unit quaternion). Kick–drift conserves
the discrete linear and angular momentum of a grain exactly. The body particles are then placed rigidly,
x_k = x_B + R(q_B) r_k⁰, and given the rigid velocity U + ω × (x_k − x_B) (no-slip in the viscosity,
physics.md §6). ``steps_per_contact`` defaults to 200, not ~20: the dashpot force jumps to γ δ̇ at the
onset of a contact, which gives sub-stepping an O(ζ/N) error in e (measured, worst entry phase, e = 0.5:
7 % at N = 20, 1.9 % at 50, 0.5 % at 200); a sub-step costs a few operations per grain pair.

Wall-pressure term (pressure.py, Adami et al. 2012 eq. 27, physics.md §6): the grains' extrapolation
ρ (g + a_pf − a_w)·(x_w − x_f) (BODY rows keep the pairwise term; fixed walls carry β_w p_f instead) can
take the body particles' acceleration a_w, which the explicit
(partitioned) coupling knows only from the previous step. Here a_w is the rigid acceleration from the liquid
and gravity alone (the DEM impulse, a spike, is left out), low-passed over ``acceleration_filter`` steps
(ā ← ā + (a − ā)/N, default N = 5), plus the centripetal term ω × (ω × r), times ``wall_acceleration``.
**The default is wall_acceleration = 0 (term off)**, from these measurements (2D, R = 6–9 dx):
fed back raw (N = 1) it made a disc of the liquid's density in a tank oscillate with a growing force
(×−1.35 per step) and made two glass discs separating through a thin liquid film blow up (×−2.3 per step,
independent of Δt, Morris viscosity); low-passed (N = 5) the first case was stable but the second blew up
with the Monaghan viscosity instead. With the term off every one of these cases was stable. Its benefit
is modest: the added-mass coefficient of a disc of twice the liquid's density came out C = 1.20 with the
term and 1.26 without (μ = 1e-5 Pa s; ideal 1, plus ≈ 0.05 for the tank's blockage). The lagged
term raises the step-to-step feedback gain of the coupling above 1 where the added mass is large (near
contact); a consistent treatment needs the body velocity inside the pressure solve (monolithic coupling).
``added_mass`` (default 0) is a further, optional stabilisation for light grains: the kick becomes
(M + m_s) ΔU = Δt (F_B + M g) + m_s Δt a_prev with m_s = added_mass · ρ_l V and a_prev the last realised
acceleration; it leaves the steady response unchanged but holds back a momentum m_s ΔU_last, so it is off
where momentum must balance exactly.

Contact (physics.md §7): the linear spring–dashpot normal model of Cundall & Strack (1979,
Géotechnique 29, 47) between the analytic surfaces, grain–grain and grain–plane,

    F_n = (k δ + γ δ̇) n,   δ = R_a + R_b − |x_a − x_b| > 0,   γ = −2 ln(e) √(m* k) / √(π² + ln² e),

m* = m_a m_b/(m_a + m_b) (m* = m_a against a plane or a fixed grain), which gives the dry normal
restitution coefficient e exactly for the linear oscillator (the dashpot may pull at the end of a contact:
that is the model whose restitution the formula gives). No tangential contact force (frictionless). The
stiffness, unless given, is chosen so that a head-on elastic impact at ``approach_speed`` reaches the
overlap ``max_overlap`` · min(R_a, R_b): k = m* (v / δ_max)². e defaults to 1 (elastic) so that all
dissipation in a wet collision comes from the liquid.
"""

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import taichi as ti

from . import geometry
from .particles import BODY, upload


@dataclass(frozen=True)
class Grain:
    """One rigid disc (2D) / sphere (3D). SI units; 2D masses are per unit depth.

    centre    initial centre [m]              radius   radius of the analytic surface [m]
    density   solid density ρ_s [kg/m³]       velocity initial centre velocity [m/s] (None: 0)
    omega     initial angular velocity [rad/s]: a scalar in 2D (about z), 3 components in 3D (None: 0)
    fixed     held in place (U = ω = 0); its force and torque are still measured
    region    optional mask region(points) → bool of the shell particles to build (e.g. a wetted cap)
    """

    centre: Sequence[float]
    radius: float
    density: float
    velocity: Sequence[float] | None = None
    omega: float | Sequence[float] | None = None
    fixed: bool = False
    region: Callable[[np.ndarray], np.ndarray] | None = None

    def __post_init__(self):
        c = np.asarray(self.centre, float).reshape(-1)
        if c.size not in (2, 3) or not np.all(np.isfinite(c)):
            raise ValueError(f"parameter centre={self.centre!r} not allowed; allowed: 2 or 3 finite coordinates")
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"parameter radius={self.radius!r} not allowed; allowed: radius > 0 m")
        if not (math.isfinite(self.density) and self.density > 0):
            raise ValueError(f"parameter density={self.density!r} not allowed; allowed: density > 0 kg/m^3")
        if self.velocity is not None and np.asarray(self.velocity).reshape(-1).size != c.size:
            raise ValueError(f"parameter velocity={self.velocity!r} not allowed; allowed: {c.size} components")
        n_rot = 1 if c.size == 2 else 3
        if self.omega is not None and np.asarray(self.omega, float).reshape(-1).size != n_rot:
            raise ValueError(f"parameter omega={self.omega!r} not allowed; allowed: {n_rot} component(s) in "
                             f"{c.size}D")

    @property
    def dim(self) -> int:
        return len(np.asarray(self.centre).reshape(-1))

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 if self.dim == 2 else 4.0 / 3.0 * math.pi * self.radius**3

    @property
    def mass(self) -> float:
        return self.density * self.volume

    @property
    def inertia(self) -> float:
        """I = M R²/2 (disc, about z) or 2 M R²/5 (solid sphere)."""
        return (0.5 if self.dim == 2 else 0.4) * self.mass * self.radius**2


@dataclass(frozen=True)
class Plane:
    """A flat wall for grain–wall contact: the grains live on the side ``normal`` points to."""

    point: Sequence[float]
    normal: Sequence[float]


def shell_thickness(params) -> float:
    """Grain-shell thickness: ≥ r_c (full adhesion, physics.md §3) and ≥ the kernel support 2h, in whole dx."""
    return math.ceil(max(params.rc, 2.0 * params.h) / params.dx - 1e-9) * params.dx


@ti.data_oriented
class RigidBodies:
    """Free rigid grains coupled to the liquid (see the module docstring for the model and citations).

    Build the grains, make their particles with :meth:`particles`, stack them with the liquid and pass
    ``bodies=`` to :class:`~taichi_isph.simulation.Simulation`, which calls :meth:`attach` and then
    :meth:`advance` once per step. A grain may have no particles (a dry grain: contact only).
    """

    def __init__(self, grains: Sequence[Grain], *, restitution: float = 1.0, max_overlap: float = 0.01,
                 approach_speed: float = 1.0, stiffness: float | None = None, planes: Sequence[Plane] = (),
                 steps_per_contact: int = 200, added_mass: float = 0.0, wall_acceleration: float = 0.0,
                 acceleration_filter: int = 5):
        grains = list(grains)
        if not grains:
            raise ValueError("grains=[] not allowed; allowed: at least one Grain")
        dims = {g.dim for g in grains}
        if len(dims) != 1:
            raise ValueError(f"grains of mixed dimension {sorted(dims)}; allowed: all 2D or all 3D")
        if not 0.0 < restitution <= 1.0:
            raise ValueError(f"parameter restitution={restitution!r} not allowed; allowed: 0 < e <= 1")
        if not 0.0 < max_overlap < 0.5:
            raise ValueError(f"parameter max_overlap={max_overlap!r} not allowed; allowed: 0 < max_overlap < 0.5")
        if not approach_speed > 0:
            raise ValueError(f"parameter approach_speed={approach_speed!r} not allowed; allowed: > 0 m/s")
        if stiffness is not None and not stiffness > 0:
            raise ValueError(f"parameter stiffness={stiffness!r} not allowed; allowed: > 0 (N/m; 2D: N/m²)")
        if not (math.isfinite(added_mass) and added_mass >= 0.0):
            raise ValueError(f"parameter added_mass={added_mass!r} not allowed; allowed: finite >= 0 (a fraction of "
                             f"the displaced liquid mass)")
        if not 0.0 <= wall_acceleration <= 1.0:
            raise ValueError(f"parameter wall_acceleration={wall_acceleration!r} not allowed; allowed: 0 <= value <= 1")
        if int(acceleration_filter) != acceleration_filter or acceleration_filter < 1:
            raise ValueError(f"parameter acceleration_filter={acceleration_filter!r} not allowed; allowed: "
                             f"integer >= 1")
        if int(steps_per_contact) != steps_per_contact or steps_per_contact < 1:
            raise ValueError(f"parameter steps_per_contact={steps_per_contact!r} not allowed; allowed: integer >= 1")
        self.grains = grains
        self.dim = dims.pop()
        self.n_bodies = len(grains)
        self.restitution, self.max_overlap, self.approach_speed = restitution, max_overlap, approach_speed
        self.stiffness, self.steps_per_contact = stiffness, int(steps_per_contact)
        self.added_mass = float(added_mass)
        self.wall_acceleration, self.acceleration_filter = float(wall_acceleration), int(acceleration_filter)
        self.planes = []
        for pl in planes:
            p0 = np.asarray(pl.point, float).reshape(-1)
            nrm = np.asarray(pl.normal, float).reshape(-1)
            if p0.size != self.dim or nrm.size != self.dim or not np.linalg.norm(nrm) > 0:
                raise ValueError(f"plane {pl!r} not allowed; allowed: point and non-zero normal of {self.dim} "
                                 f"components")
            self.planes.append((p0, nrm / np.linalg.norm(nrm)))
        self._pair_k, self._pair_g, self._plane_k, self._plane_g, self.contact_time = self._contact_coefficients()
        self.substeps = 1
        self.sim = None

    # -- set-up -----------------------------------------------------------------------------------
    def _spring(self, m_eff: float, r_min: float) -> tuple[float, float]:
        """(k, γ) of a contact of reduced mass m* (Cundall & Strack 1979; physics.md §7)."""
        k = self.stiffness
        if k is None:  # a head-on elastic impact at approach_speed reaches the overlap max_overlap · r_min
            k = m_eff * (self.approach_speed / (self.max_overlap * r_min)) ** 2
        le = math.log(self.restitution)
        gamma = -2.0 * le * math.sqrt(m_eff * k) / math.sqrt(math.pi**2 + le**2)
        return k, gamma

    def _contact_coefficients(self):
        nb, npl = self.n_bodies, max(len(self.planes), 1)
        pk, pg = np.zeros((nb, nb)), np.zeros((nb, nb))
        wk, wg = np.zeros((nb, npl)), np.zeros((nb, npl))
        t_c = math.inf
        for a, ga in enumerate(self.grains):
            for b, gb in enumerate(self.grains):
                if b == a or (ga.fixed and gb.fixed):
                    continue
                m_eff = gb.mass if ga.fixed else ga.mass if gb.fixed else ga.mass * gb.mass / (ga.mass + gb.mass)
                pk[a, b], pg[a, b] = self._spring(m_eff, min(ga.radius, gb.radius))
                t_c = min(t_c, math.pi * math.sqrt(m_eff / pk[a, b]))
            for w in range(len(self.planes)):
                if not ga.fixed:
                    wk[a, w], wg[a, w] = self._spring(ga.mass, ga.radius)
                    t_c = min(t_c, math.pi * math.sqrt(ga.mass / wk[a, w]))
        return pk, pg, wk, wg, t_c

    def particles(self, params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Shell particles of every grain: (x, kind, body). Thickness :func:`shell_thickness` (a full disc or
        ball when that exceeds the radius), on the centre-aligned lattice of spacing dx."""
        if params.dim != self.dim:
            raise ValueError(f"params.dim={params.dim} but the grains are {self.dim}D; allowed: equal")
        t = shell_thickness(params)
        xs, ids = [], []
        for b, g in enumerate(self.grains):
            x = geometry.spherical_shell(g.centre, g.radius, min(t, g.radius), params.dx, region=g.region)
            xs.append(x)
            ids.append(np.full(len(x), b, np.int32))
        x = np.vstack(xs) if xs else np.zeros((0, self.dim))
        body = np.concatenate(ids)
        return x, np.full(len(x), BODY, np.int32), body

    def attach(self, sim) -> None:
        """Bind to a Simulation (called by it): collect the body particles, store their body-frame offsets,
        allocate the fields and give the particles the rigid velocity."""
        if self.sim is not None:
            raise ValueError("these RigidBodies are already attached to a Simulation; allowed: one")
        ps, params = sim.particles, sim.params
        if params.dim != self.dim:
            raise ValueError(f"Simulation dim={params.dim} but the grains are {self.dim}D; allowed: equal")
        self.sim = sim
        self.ps, self.nb, self.gravity = ps, sim.neighbours, sim.gravity
        self.a_p = sim.pressure.a_body
        self.m_particle = params.mass
        self.serial = bool(sim.neighbours.deterministic)
        s = ps.to_numpy(storage_order=True)  # members are storage slots (body particles keep theirs)
        members = np.flatnonzero(s["kind"] == BODY).astype(np.int32)
        ids = s["body"][members]
        if members.size and (ids.min() < 0 or ids.max() >= self.n_bodies):
            raise ValueError(f"BODY particles carry body ids {sorted(set(ids.tolist()))}; allowed: 0 <= id < "
                             f"{self.n_bodies} (one per Grain)")
        d, nb, n_rot = self.dim, self.n_bodies, (1 if self.dim == 2 else 3)
        self.n_rot = n_rot
        centres = np.array([np.asarray(g.centre, float) for g in self.grains])
        vel = np.array([np.zeros(d) if g.velocity is None or g.fixed else np.asarray(g.velocity, float)
                        for g in self.grains])
        omg = np.array([np.zeros(n_rot) if g.fixed or g.omega is None else np.asarray(g.omega, float).reshape(-1)
                        for g in self.grains])
        self.n_members = int(members.size)
        cap = max(self.n_members, 1)
        vec, rot = ti.types.vector(d, float), ti.types.vector(n_rot, float)
        self.members = ti.field(ti.i32, cap)          # particle index of each body particle
        self.r0 = ti.field(vec, cap)                  # body-frame offset x_k − x_B at attach [m]
        self.x_cm = ti.field(vec, nb)                 # centre [m]
        self.u = ti.field(vec, nb)                    # centre velocity [m/s]
        self.omega = ti.field(rot, nb)                # angular velocity [rad/s] (2D: about z)
        self.theta = ti.field(float, nb)              # 2D orientation angle [rad]
        self.quat = ti.Vector.field(4, float, nb)     # 3D orientation, unit quaternion (w, x, y, z)
        self.mass = ti.field(float, nb)               # grain mass M [kg] (2D: per unit depth)
        self.m_stab = ti.field(float, nb)             # stabilising added mass m_s = added_mass ρ_l V [kg]
        self.u_start = ti.field(vec, nb)              # U at the start of the step [m/s]
        self.a_prev = ti.field(vec, nb)               # realised centre acceleration of the last step [m/s²]
        self.u_kick = ti.field(vec, nb)               # U after the liquid kick, before the DEM contacts [m/s]
        self.omega_start = ti.field(rot, nb)          # ω at the start of the step [rad/s]
        self.a_filt = ti.field(vec, nb)               # low-passed liquid-driven centre acceleration [m/s²]
        self.alpha_filt = ti.field(rot, nb)           # low-passed angular acceleration [rad/s²]
        self.wall_accel = ti.field(float, ())         # the factor wall_acceleration (0-D: not compiled in)
        self.inertia = ti.field(float, nb)            # moment of inertia I [kg m²]
        self.radius = ti.field(float, nb)             # analytic radius [m]
        self.fixed = ti.field(ti.i32, nb)
        self.force = ti.field(vec, nb)                # liquid force Σ m a (pairwise + viscous + pressure) [N]
        self.torque = ti.field(rot, nb)               # its torque about x_B [N m]
        self.f_contact = ti.field(vec, nb)            # DEM force of the last sub-step [N]
        self.impulse_contact = ti.field(vec, nb)      # DEM impulse over the last step [N s]
        npl = max(len(self.planes), 1)
        self.k_pair = ti.field(float, (nb, nb))
        self.g_pair = ti.field(float, (nb, nb))
        self.k_plane = ti.field(float, (nb, npl))
        self.g_plane = ti.field(float, (nb, npl))
        self.plane_point = ti.field(vec, npl)
        self.plane_normal = ti.field(vec, npl)
        self.n_planes = len(self.planes)
        if self.n_members:
            upload(self.members, members)
            upload(self.r0, s["x"][members] - centres[ids])
        upload(self.x_cm, centres)
        upload(self.u, vel)
        upload(self.omega, omg)
        self.theta.fill(0.0)
        upload(self.quat, np.tile([1.0, 0.0, 0.0, 0.0], (nb, 1)))
        upload(self.mass, np.array([g.mass for g in self.grains]))
        upload(self.m_stab, np.array([self.added_mass * params.rho0 * g.volume for g in self.grains]))
        self.a_prev.fill(0)
        self.a_filt.fill(0)
        self.alpha_filt.fill(0)
        self.wall_accel[None] = self.wall_acceleration
        upload(self.inertia, np.array([g.inertia for g in self.grains]))
        upload(self.radius, np.array([g.radius for g in self.grains]))
        upload(self.fixed, np.array([int(g.fixed) for g in self.grains], np.int32))
        self._upload_contacts()
        if self.planes:
            upload(self.plane_point, np.array([p for p, _ in self.planes]))
            upload(self.plane_normal, np.array([n for _, n in self.planes]))
        self.force.fill(0)
        self.torque.fill(0)
        self.f_contact.fill(0)
        self.impulse_contact.fill(0)
        if self.n_members:
            self._place(1.0, 0)

    def set_fixed(self, index: int, fixed: bool) -> None:
        """Hold grain ``index`` in place (velocity and spin set to 0) or release it, e.g. after the liquid
        around it has settled; the contact coefficients follow (m* of a contact with a held grain)."""
        if not 0 <= index < self.n_bodies:
            raise ValueError(f"grain index={index} not allowed; allowed: 0 <= index < {self.n_bodies}")
        self.grains[index] = dataclasses.replace(self.grains[index], fixed=bool(fixed))
        self._pair_k, self._pair_g, self._plane_k, self._plane_g, self.contact_time = self._contact_coefficients()
        if self.sim is None:
            return
        self.fixed[index] = int(bool(fixed))
        self.a_prev[index] = [0.0] * self.dim
        if fixed:
            self.u[index] = [0.0] * self.dim
            self.omega[index] = [0.0] * self.n_rot
        self._upload_contacts()

    def _upload_contacts(self) -> None:
        upload(self.k_pair, self._pair_k)
        upload(self.g_pair, self._pair_g)
        upload(self.k_plane, self._plane_k)
        upload(self.g_plane, self._plane_g)

    # -- checkpoints ------------------------------------------------------------------------------
    _STATE = ("x_cm", "u", "omega", "theta", "quat", "a_prev", "a_filt", "alpha_filt", "fixed", "r0", "members")

    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        """The grains' dynamic state (centres, velocities, orientations, filters, held flags, body-frame
        offsets) as ``grain_*`` arrays for :meth:`Simulation.save_checkpoint`."""
        if self.sim is None:
            raise RuntimeError("checkpoint_arrays before attach; pass bodies= to Simulation")
        return {f"grain_{k}": getattr(self, k).to_numpy() for k in self._STATE}

    def restore(self, arrays) -> None:
        """Set the state saved by :meth:`checkpoint_arrays` (same grains, same particles) and place the body
        particles accordingly; called by :meth:`Simulation.from_checkpoint`."""
        if self.sim is None:
            raise RuntimeError("restore before attach; pass bodies= to Simulation")
        missing = [k for k in self._STATE if f"grain_{k}" not in arrays]
        if missing:
            raise ValueError(f"checkpoint lacks grain arrays {missing}; allowed: one written with these grains")
        nb = np.asarray(arrays["grain_x_cm"]).shape[0]
        if nb != self.n_bodies or not np.array_equal(arrays["grain_members"], self.members.to_numpy()):
            raise ValueError(f"checkpoint holds {nb} grains with other body particles; allowed: the "
                             f"{self.n_bodies} grains of the original run, built the same way")
        for k in self._STATE:
            upload(getattr(self, k), np.asarray(arrays[f"grain_{k}"]))
        fixed = np.asarray(arrays["grain_fixed"]).astype(bool)
        self.grains = [dataclasses.replace(g, fixed=bool(f)) for g, f in zip(self.grains, fixed, strict=True)]
        self._pair_k, self._pair_g, self._plane_k, self._plane_g, self.contact_time = self._contact_coefficients()
        self._upload_contacts()
        if self.n_members:
            self._place(1.0, 0)

    def set_velocity(self, index: int, velocity: Sequence[float], omega: float | Sequence[float] | None = None) -> None:
        """Give grain ``index`` the centre velocity ``velocity`` [m/s] (and spin ``omega``), releasing it if
        held, e.g. to launch it once the liquid around it has relaxed. Its particles get the rigid velocity
        at once (no-slip in the next step)."""
        if not 0 <= index < self.n_bodies:
            raise ValueError(f"grain index={index} not allowed; allowed: 0 <= index < {self.n_bodies}")
        u = np.asarray(velocity, float).reshape(-1)
        if u.size != self.dim or not np.all(np.isfinite(u)):
            raise ValueError(f"parameter velocity={velocity!r} not allowed; allowed: {self.dim} finite components")
        if self.sim is None:
            raise RuntimeError("set_velocity before attach; pass bodies= to Simulation first")
        if self.grains[index].fixed:
            self.set_fixed(index, False)
        self.u[index] = u.tolist()
        if omega is not None:
            self.omega[index] = np.asarray(omega, float).reshape(self.n_rot).tolist()
        self.a_prev[index] = [0.0] * self.dim
        if self.n_members:
            self._place(1.0, 0)

    # -- small vector helpers (dimension-generic) -------------------------------------------------
    @ti.func
    def _cross(self, r, f):
        """r × f as an n_rot vector (2D: the z component)."""
        res = ti.Vector.zero(float, self.n_rot)
        if ti.static(self.dim == 2):
            res = ti.Vector([r[0] * f[1] - r[1] * f[0]])
        else:
            res = r.cross(f)
        return res

    @ti.func
    def _spin(self, w, r):
        """ω × r."""
        res = ti.Vector.zero(float, self.dim)
        if ti.static(self.dim == 2):
            res = ti.Vector([-w[0] * r[1], w[0] * r[0]])
        else:
            res = w.cross(r)
        return res

    @ti.func
    def _rotate(self, b, r):
        """R(orientation of body b) r."""
        res = r
        if ti.static(self.dim == 2):
            c, s = ti.cos(self.theta[b]), ti.sin(self.theta[b])
            res = ti.Vector([c * r[0] - s * r[1], s * r[0] + c * r[1]])
        else:
            q = self.quat[b]
            qv = ti.Vector([q[1], q[2], q[3]])
            t = 2.0 * qv.cross(r)
            res = r + q[0] * t + qv.cross(t)
        return res

    # -- one step ---------------------------------------------------------------------------------
    @ti.kernel
    def _reduce(self):
        """F_B, T_B = Σ_k m a_k (pairwise + viscous + pressure from the liquid); a_k = ps.a − g + a_p."""
        for b in range(self.n_bodies):
            self.force[b] = ti.Vector.zero(float, self.dim)
            self.torque[b] = ti.Vector.zero(float, self.n_rot)
        ti.loop_config(serialize=self.serial)  # deterministic sums on the CPU (bit-identical reruns)
        for k in range(self.n_members):
            i = self.members[k]
            b = self.ps.body[i]
            f = self.m_particle * (self.ps.a[i] - self.gravity[None] + self.a_p[i])
            self.force[b] += f
            self.torque[b] += self._cross(self.ps.x[i] - self.x_cm[b], f)

    @ti.kernel
    def _kick(self, dt: float):
        """U ← U + Δt (F_B + M g + m_s a_prev)/(M + m_s), ω ← ω + Δt T_B/I (isotropic I: no gyroscopic term).
        m_s = 0 (the default) is the plain Newton–Euler kick."""
        for b in range(self.n_bodies):
            self.impulse_contact[b] = ti.Vector.zero(float, self.dim)
            self.u_start[b] = self.u[b]
            self.omega_start[b] = self.omega[b]
            if self.fixed[b] == 0:
                m, ms = self.mass[b], self.m_stab[b]
                self.u[b] += dt * (self.force[b] + m * self.gravity[None] + ms * self.a_prev[b]) / (m + ms)
                self.omega[b] += dt * self.torque[b] / self.inertia[b]
            self.u_kick[b] = self.u[b]

    @ti.kernel
    def _realised(self, dt: float, beta: float):
        """a_prev (the stabilisation) and the low-passed liquid-driven accelerations ā ← ā + β (a − ā)."""
        for b in range(self.n_bodies):
            self.a_prev[b] = (self.u[b] - self.u_start[b]) / dt
            self.a_filt[b] += beta * ((self.u_kick[b] - self.u_start[b]) / dt - self.a_filt[b])
            self.alpha_filt[b] += beta * ((self.omega[b] - self.omega_start[b]) / dt - self.alpha_filt[b])

    @ti.kernel
    def _contacts(self, dt: float, n_sub: ti.i32):
        """Linear spring–dashpot normal contacts (Cundall & Strack 1979), n_sub symplectic-Euler sub-steps."""
        dts = dt / n_sub
        ti.loop_config(serialize=True)
        for _s in range(n_sub):
            for b in range(self.n_bodies):
                self.f_contact[b] = ti.Vector.zero(float, self.dim)
            for a in range(self.n_bodies):
                for b in range(a + 1, self.n_bodies):
                    if self.k_pair[a, b] > 0.0:
                        d = self.nb.disp(self.x_cm[a], self.x_cm[b])   # from b to a
                        dist = d.norm()
                        overlap = self.radius[a] + self.radius[b] - dist
                        if overlap > 0.0 and dist > 0.0:
                            n = d / dist
                            rate = -(self.u[a] - self.u[b]).dot(n)    # dδ/dt
                            f = (self.k_pair[a, b] * overlap + self.g_pair[a, b] * rate) * n
                            self.f_contact[a] += f
                            self.f_contact[b] -= f
                for w in range(self.n_planes):
                    if self.k_plane[a, w] > 0.0:
                        n = self.plane_normal[w]
                        overlap = self.radius[a] - (self.x_cm[a] - self.plane_point[w]).dot(n)
                        if overlap > 0.0:
                            rate = -self.u[a].dot(n)
                            self.f_contact[a] += (self.k_plane[a, w] * overlap + self.g_plane[a, w] * rate) * n
            for b in range(self.n_bodies):
                if self.fixed[b] == 0:
                    self.u[b] += dts * self.f_contact[b] / self.mass[b]
                    self.x_cm[b] += dts * self.u[b]
                self.impulse_contact[b] += dts * self.f_contact[b]

    @ti.kernel
    def _orient(self, dt: float):
        """θ ← θ + ω Δt (2D); q ← exp(ω Δt / 2) q (3D, the exact rotation by |ω|Δt about ω)."""
        for b in range(self.n_bodies):
            if self.fixed[b] == 0:
                if ti.static(self.dim == 2):
                    self.theta[b] += dt * self.omega[b][0]
                else:
                    w = self.omega[b]
                    wn = w.norm()
                    if wn > 0.0:
                        half = 0.5 * wn * dt
                        axis = w / wn * ti.sin(half)
                        dq = ti.Vector([ti.cos(half), axis[0], axis[1], axis[2]])
                        q = self.quat[b]
                        qn = ti.Vector([
                            dq[0] * q[0] - dq[1] * q[1] - dq[2] * q[2] - dq[3] * q[3],
                            dq[0] * q[1] + dq[1] * q[0] + dq[2] * q[3] - dq[3] * q[2],
                            dq[0] * q[2] - dq[1] * q[3] + dq[2] * q[0] + dq[3] * q[1],
                            dq[0] * q[3] + dq[1] * q[2] - dq[2] * q[1] + dq[3] * q[0]])
                        self.quat[b] = qn / qn.norm()

    @ti.kernel
    def _place(self, dt: float, with_acceleration: ti.i32):
        """x_k = x_B + R r_k⁰, u_k = U + ω × (x_k − x_B), a_w,k = (u_k − u_k^n)/Δt (ps.v0 holds u_k^n)."""
        for k in range(self.n_members):
            i = self.members[k]
            b = self.ps.body[i]
            r = self._rotate(b, self.r0[k])
            v = self.u[b] + self._spin(self.omega[b], r)
            a_w = self.wall_accel[None] * (self.a_filt[b] + self._spin(self.alpha_filt[b], r)
                                            + self._spin(self.omega[b], self._spin(self.omega[b], r)))
            if self.fixed[b] or not with_acceleration:
                a_w = ti.Vector.zero(float, self.dim)
            if self.fixed[b]:
                v = ti.Vector.zero(float, self.dim)
            self.ps.x[i] = self.x_cm[b] + r
            self.ps.a_w[i] = a_w
            self.ps.v[i] = v

    def advance(self, dt: float) -> None:
        """Forces → Newton–Euler kick → sub-cycled DEM contact and drift → orientation → body particles.

        Call after the pressure correction (the body particles' ``a`` and ``a_body`` are complete) and
        before the liquid advection.
        """
        if self.sim is None:
            raise RuntimeError("RigidBodies.advance before attach; pass bodies= to Simulation")
        self._reduce()
        self._kick(dt)
        self.substeps = max(1, math.ceil(self.steps_per_contact * dt / self.contact_time)) \
            if math.isfinite(self.contact_time) else 1
        self._contacts(dt, self.substeps)
        self._orient(dt)
        self._realised(dt, 1.0 / self.acceleration_filter)
        if self.n_members:
            self._place(dt, 1)

    # -- read-out ---------------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        """Per-grain arrays: centre, velocity, omega, force (liquid), torque, contact impulse of the last step."""
        return {"x": self.x_cm.to_numpy(), "u": self.u.to_numpy(), "omega": self.omega.to_numpy(),
                "force": self.force.to_numpy(), "torque": self.torque.to_numpy(),
                "impulse_contact": self.impulse_contact.to_numpy(),
                "theta": self.theta.to_numpy(), "quat": self.quat.to_numpy(),
                "mass": self.mass.to_numpy(), "inertia": self.inertia.to_numpy(),
                "radius": self.radius.to_numpy()}

    def momentum(self) -> tuple[np.ndarray, np.ndarray]:
        """(Σ M U, Σ M x_B × U + I ω): the grains' linear and angular momentum about the origin
        (2D: the z component, shape (1,))."""
        s = self.state()
        m = s["mass"][:, None]
        p = (m * s["u"]).sum(axis=0)
        if self.dim == 2:
            lz = m[:, 0] * (s["x"][:, 0] * s["u"][:, 1] - s["x"][:, 1] * s["u"][:, 0]) + s["inertia"] * s["omega"][:, 0]
            return p, np.array([lz.sum()])
        return p, (m * np.cross(s["x"], s["u"]) + s["inertia"][:, None] * s["omega"]).sum(axis=0)


__all__ = ["Grain", "Plane", "RigidBodies", "shell_thickness"]
