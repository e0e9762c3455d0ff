"""Pressure projection of ISPH with the improved free-surface treatment (physics.md §4–6).

PPE (Cummins & Rudman 1999, J. Comput. Phys. 152, 584), written as A p = b with A symmetric
positive definite:

    (A p)_i = D_i p_i − Σ_j B_ij p_j,   B_ij = −8 m/(ρ_i+ρ_j)² · r_ij·∇_iW_ij / (r_ij² + 0.01 h²)  (≥ 0)
    b_i     = −∇·u*_i / Δt + α max(ρ_i − ρ_ref, 0) / (ρ_ref Δt²)

with the divergence in difference form ∇·u*_i = Σ_j V_j (u*_j − u*_i)·∇_iW_ij (no spurious source
for uniform motion at a truncated surface) and the compression-only density-invariance term of
weight α (Shao & Lo 2003, Adv. Water Resour. 26, 787). Free surface (Nair & Tomar 2014, Comput.
Fluids 102, 304): the missing support of a surface particle is filled with p = 0 ghosts, so
D_i = max(Σ_j B_ij, A_full), with A_full the diagonal of a full-support particle *measured on the
lattice*; no surface detector enters the PPE. Solved by preconditioned CG, warm-started: Jacobi, or for
large systems the aggregation-multigrid V-cycle of multigrid.py.

Solid particles (physics.md §6), never clamped to p ≥ 0: the hydrostatic extrapolation of Adami et al.
(2012, J. Comput. Phys. 231, 7057, eq. 27), weighted by the PPE coefficients B_wf instead of W_wf so that it
is solved *with* the liquid rows (the matrix stays symmetric positive definite and the wall pressure is not
lagged by a step: a lagged Shepard extrapolation let a hydrostatic column sink). Fixed walls (WALL) carry
the adhesion's share β_w of the liquid's pressure,

    p_w = [β_w Σ_f B_wf p_f + Σ_f B_wf ρ (g − a_w)·(x_w − x_f)] / Σ_f B_wf,   β_w = min(s_sl/s_ll, 1) (≥ 0.01),

because the liquid's solved pressure carries the virial of its cohesion s_ll (the bulk P0, falling to 0
across the interface) and a wall interacts with the liquid through s_sl = β s_ll, whose virial is β times
the liquid's *local* one (docs/measurements.md, "The wall's share of the liquid pressure"). With β_w = 1 (no
surface tension) it is Adami's extrapolation. The unknown of a wall row is q_w = p_w/β_w and the row is
multiplied by β_w: off-diagonals −β_w B_wf both ways, so A stays symmetric, and positive definite for
β_w ≤ 1 (each liquid–wall pair adds B_wf (p_f − β_w q_w)² + β_w (1 − β_w) B_wf q_w² to the energy form).
With ``SimParams.wall_pressure = "local"`` a WALL particle has no row and no pressure of its own: in each
liquid–wall pair it takes the liquid particle's,

    p_w^(i) = β_w p_i + ρ (g − a_w)·(x_w − x_i),

so the liquid row i gains β_w Σ_w B_iw on nothing but its diagonal (D_i − β_w Σ_w B_iw, still ≥ Σ_f B_if for
β_w ≤ 1) and its right-hand side, and the gradient uses the same p_w^(i). A flat wall then pushes every liquid
particle along its normal only. The solved share above varies along the wall across a contact line (it falls
with the liquid's pressure where the wall's liquid neighbours thin out), and that variation pushes the liquid
along the wall: +0.36 σ cos θ0 per face up the plates of the capillary rise (tools/wall_forces.py,
docs/measurements.md, "A tangential line force at the contact line").
Rigid grains (BODY) keep Adami's form with the liquid's pairwise acceleration added instead (physics.md
§10), p_w = Σ_f B_wf [p_f + ρ (g + a_f^pf − a_w)·(x_w − x_f)] / Σ_f B_wf: on their lattice-cut shells the
wall's share alone let 349–412 liquid particles into the 3D grains of the drainage case. Wall particles as
plain PPE unknowns with u* = u_wall were tried and let the liquid penetrate the wall: the max-rule
diagonal makes the wall's far side a p = 0 surface.

Pressure gradient: the symmetric, momentum-conserving form (paper eq. 2)
    a_i^p = −Σ_j m (p_i/ρ_i² + p_j/ρ_j²) ∇_iW_ij        (ρ = ρ0: incompressible)
"""

import numpy as np
import taichi as ti

from . import kernels, runtime
from .multigrid import AggregationMultigrid
from .particles import BODY, LIQUID, WALL


def coefficients_np(r, h: float, dim: int, mass: float, rho0: float):
    """B_ij = −2 m/ρ0² · r dW/dr/(r² + 0.01 h²) at distances r > 0 (NumPy; ``PressureProjection.coef_from``)."""
    return -2.0 * mass / rho0**2 * r * kernels.dw_dr_np(r, h, dim) / (r**2 + 0.01 * h * h)


def lattice_sums(dim: int, dx: float, h: float, mass: float, rho0: float) -> dict[str, float]:
    """Full-support sums on the square/cubic lattice: ρ_ref = m Σ W and A_full = Σ_j B_ij."""
    n = int(np.ceil(2.0 * h / dx)) + 1
    g = np.arange(-n, n + 1) * dx
    pts = np.stack(np.meshgrid(*([g] * dim), indexing="ij"), axis=-1).reshape(-1, dim)
    r = np.linalg.norm(pts, axis=1)
    rho_ref = mass * kernels.w_np(r, h, dim).sum()
    b = coefficients_np(r[r > 0], h, dim, mass, rho0)
    return {"rho_ref": float(rho_ref), "a_full": float(b.sum())}


@ti.data_oriented
class PressureProjection:
    WALL_SHARE_MIN = 0.01  # floor of β_w: a wall row scaled by 0 would be singular (β = 0: no adhesion)

    def __init__(self, particles, neighbours, params, strengths=None, walls: bool = True):
        """``strengths`` (capillary.PairStrengths) set the walls' share β_w = min(s_sl/s_ll, 1), at least
        WALL_SHARE_MIN; 1 without them, without surface tension or without WALL particles (``walls``). A
        constant of the compiled kernels (a field written here would split the Taichi SNode tree once more per
        Simulation)."""
        s_ll, s_sl = (strengths.s_ll, strengths.s_sl) if strengths is not None and walls else (0.0, 0.0)
        beta = s_sl / s_ll if s_ll > 0.0 else 1.0
        self.wall_share = min(max(beta, self.WALL_SHARE_MIN), 1.0)
        self.local_walls = params.wall_pressure == "local"  # a constant of the compiled kernels
        self.ps, self.nb = particles, neighbours
        self.dim = params.dim
        self.h = params.h
        self.a_d = kernels.alpha(params.dim, params.h)
        self.mass, self.rho0 = params.mass, params.rho0
        self.vol = params.particle_volume
        self.alpha = params.density_relax
        self.tol, self.max_iter = params.cg_tol, params.cg_max_iter
        sums = lattice_sums(params.dim, params.dx, params.h, params.mass, params.rho0)
        self.rho_ref, self.a_full = sums["rho_ref"], sums["a_full"]
        cap = particles.capacity
        self.solved = ti.field(ti.i32, cap)     # 1: p is a PPE unknown
        self.diag = ti.field(float, cap)        # D_i
        self.b = ti.field(float, cap)
        self.r = ti.field(float, cap)
        self.z = ti.field(float, cap)
        self.d = ti.field(float, cap)
        self.q = ti.field(float, cap)
        # B_ij of the kernel neighbours, built once per step and reused by every CG iteration, or (on_the_fly)
        # recomputed from the positions in every product: 8 bytes per neighbour (3.6 KB per particle in 3D)
        # against a few flops per neighbour. stored_f32: stored in single precision (4 bytes per neighbour) and the
        # diagonal summed from the same rounded values, so A is exactly the matrix whose entries are stored
        # (symmetric, and the rows of full support still sum to their diagonal); vectors and sums stay in float
        self.stored = params.ppe_coefficients in ("stored", "stored_f32")
        self.coef_dtype = ti.f32 if params.ppe_coefficients == "stored_f32" else float
        self.B = ti.field(self.coef_dtype, neighbours.entries if self.stored else 1)
        # pressure-gradient acceleration of BODY particles from their liquid neighbours [m/s²]: the exact
        # reaction of the liquid's, summed into the force on a rigid grain (rigid.py)
        self.a_body = ti.Vector.field(self.dim, float, cap)
        self.iterations = 0
        self.residual = 0.0
        self.method = ""  # how the last solve ran: "serial" (Jacobi), "jacobi" or "multigrid"
        # the serial solve pays on a CPU's thread pool only: on a GPU one thread would run it (never serial)
        self.serial_cg_entries = params.cg_serial_entries if runtime.on_cpu() else -1
        self.mg = AggregationMultigrid.build(self, params)  # None: Jacobi (see multigrid.py)

    @ti.func
    def share(self, k):
        """β_w for a WALL particle of kind k, 1 for the others: the scale of its unknown, p = β_w q."""
        return ti.select(k == WALL, self.wall_share, 1.0)

    # -- B_ij -------------------------------------------------------------------------------------
    @ti.func
    def coef(self, r_ij):
        r2 = r_ij.norm_sqr()
        return self.coef_from(r2, kernels.dw_dr_over_r(ti.sqrt(r2), self.h, self.a_d))

    @ti.func
    def _rounded(self, b):
        """b as the stored coefficient holds it (rounded to f32 with ``ppe_coefficients="stored_f32"``)."""
        return ti.cast(ti.cast(b, self.coef_dtype), float)

    @ti.func
    def coef_from(self, r2, g):
        """B_ij = −2 m/ρ0² · r dW/dr/(r² + 0.01 h²) from r2 = r² and g = (dW/dr)/r (``kernels.dw_dr_over_r``)."""
        return -2.0 * self.mass / self.rho0**2 * r2 * g / (r2 + 0.01 * self.h * self.h)

    @ti.func
    def _wall_hydrostatic(self, w, r_iw, g):
        """ρ (g − a_w)·(x_w − x_i) for a WALL particle w at r_iw = x_i − x_w from liquid particle i: the part of the
        local wall pressure p_w^(i) = β_w p_i + ρ (g − a_w)·(x_w − x_i) that is not the liquid's own (module
        docstring); one formula for the PPE row and the gradient."""
        return -self.rho0 * (g[None] - self.ps.a_w[w]).dot(r_iw)

    @ti.func
    def _solid_density(self, i):
        """Kernel-summation density ρ_i = Σ_j m W_ij (all kinds) of a solid particle (output only; a liquid row
        sums its own in ``_assemble``'s row loop, where it enters the density-invariance term). A solid particle
        with an empty row, i.e. with no liquid within 2h (its list is not built then: neighbours.py, ``_lists``),
        reads ρ0."""
        x = ti.static(self.ps.x)
        nb = self.nb
        s = self.mass * kernels.w(0.0, self.h, self.a_d)
        k0, k1 = nb.row(i)
        for k in range(k0, k1):
            s += self.mass * kernels.w(nb.disp(x[i], x[nb.nbr[k]]).norm(), self.h, self.a_d)
        if k1 == k0:
            s = self.rho0
        self.ps.rho[i] = s

    @ti.kernel
    def _assemble(self, n: ti.i32, dt: float, g: ti.template()):
        """Liquid rows: the PPE. Solid rows (solid particles with liquid in their support): the B-weighted
        hydrostatic extrapolation Σ_f B_wf (p_w − p_f) = Σ_f B_wf ρ (g + a_f^pf − a_w)·(x_w − x_f),
        solved together with the liquid so that the matrix stays symmetric and nothing is lagged. The
        kernel-summation density ρ_i (stored in ``ps.rho``) is summed in the same loops: a liquid row's in its row
        loop, a solid particle's in the first loop."""
        x, v, kind = ti.static(self.ps.x, self.ps.v, self.ps.kind)
        nb = self.nb
        for i in range(n):
            if kind[i] != LIQUID:
                self._solid_density(i)
            solved = 1 if kind[i] == LIQUID else 0
            if kind[i] != LIQUID and not (ti.static(self.local_walls) and kind[i] == WALL):  # local: no wall rows
                k0, k1 = nb.row(i)
                for k in range(k0, k1):
                    if kind[nb.nbr[k]] == LIQUID:
                        solved = 1
            self.solved[i] = solved
            if not solved:
                self.ps.p[i] = 0.0
            elif kind[i] == WALL:
                self.ps.p[i] /= self.wall_share  # warm start: the unknown is q_w = p_w/β_w
        for i in range(n):
            diag, rhs = 0.0, 0.0
            if kind[i] == LIQUID:
                div = 0.0
                wall_b = 0.0
                rho = self.mass * kernels.w(0.0, self.h, self.a_d)
                k0, k1 = nb.row(i)
                for k in range(k0, k1):
                    j = nb.nbr[k]
                    r_ij = nb.disp(x[i], x[j])
                    r2 = r_ij.norm_sqr()
                    r = ti.sqrt(r2)
                    rho += self.mass * kernels.w(r, self.h, self.a_d)
                    dw = kernels.dw_dr_over_r(r, self.h, self.a_d)
                    grad = dw * r_ij
                    bij = self._rounded(self.coef_from(r2, dw))
                    if ti.static(self.stored):
                        self.B[k] = ti.cast(bij * self.share(kind[j]), self.coef_dtype)
                    if ti.static(self.local_walls):
                        if kind[j] == WALL:  # −B_ij p_w^(i) of the row: β_w B_ij p_i to the diagonal, the rest to b
                            if ti.static(self.stored):
                                self.B[k] = 0.0
                            wall_b += bij
                            rhs += bij * self._wall_hydrostatic(j, r_ij, g)
                    diag += bij
                    div += self.vol * (v[j] - v[i]).dot(grad)
                self.ps.rho[i] = rho
                rhs += -div / dt + self.alpha * ti.max(rho - self.rho_ref, 0.0) / (self.rho_ref * dt * dt)
                diag = ti.max(diag, self.a_full) - self.wall_share * wall_b
            elif self.solved[i]:
                share = self.share(kind[i])
                k0, k1 = nb.row(i)
                for k in range(k0, k1):
                    j = nb.nbr[k]
                    bij = 0.0
                    if kind[j] == LIQUID:
                        r_wj = nb.disp(x[i], x[j])
                        bij = self._rounded(self.coef(r_wj))
                        a_pf = ti.Vector.zero(float, self.dim)  # grains only (module docstring)
                        if kind[i] == BODY:
                            a_pf = self.ps.a_pf[j]
                        rhs += bij * self.rho0 * (g[None] + a_pf - self.ps.a_w[i]).dot(r_wj)
                        bij = self._rounded(bij * share)
                    if ti.static(self.stored):
                        self.B[k] = ti.cast(bij, self.coef_dtype)
                    diag += bij
                if diag <= 0.0:
                    # liquid only at the support's edge, where B_wf rounds to 0 in f32: no coupling, not solved
                    self.solved[i] = 0
                    self.ps.p[i] = 0.0
                    rhs, diag = 0.0, 1.0
            else:
                diag = 1.0
            self.b[i] = rhs
            self.diag[i] = diag

    @ti.func
    def _apply(self, src: ti.template(), i):
        """(A src)_i for a solved particle i, from B_ij stored or recomputed (B = 0 between solid particles).
        No test of j being solved: src is 0 on every unsolved particle (p is zeroed in _assemble, r, z
        and d in _cg_init), so its term vanishes; one gather per neighbour fewer."""
        x, kind = ti.static(self.ps.x, self.ps.kind)
        nb = self.nb
        s = self.diag[i] * src[i]
        k0, k1 = nb.row(i)
        for k in range(k0, k1):
            j = nb.nbr[k]
            if ti.static(self.stored):
                s -= self.B[k] * src[j]
            elif kind[i] == LIQUID or kind[j] == LIQUID:
                s -= self.coef(nb.disp(x[i], x[j])) * self.share(kind[i]) * self.share(kind[j]) * src[j]
        return s

    # -- Jacobi-PCG, one row at a time: shared by the parallel kernels and the serial solve ----------
    @ti.func
    def _init_row(self, i):
        """r_i = b_i − (A p)_i, z_i = d_i = r_i/D_i (0 on an unsolved row); returns (r_i z_i, b_i²)."""
        rz, bb = 0.0, 0.0
        if self.solved[i]:
            res = self.b[i] - self._apply(self.ps.p, i)
            self.r[i] = res
            self.z[i] = res / self.diag[i]
            self.d[i] = self.z[i]
            rz, bb = res * self.z[i], self.b[i] * self.b[i]
        else:
            self.r[i] = 0.0
            self.z[i] = 0.0
            self.d[i] = 0.0
        return rz, bb

    @ti.func
    def _direction_row(self, i, beta):
        if self.solved[i]:
            self.d[i] = self.z[i] + beta * self.d[i]

    @ti.func
    def _product_row(self, i):
        """q_i = (A d)_i; returns d_i q_i (0 on an unsolved row)."""
        dq = 0.0
        if self.solved[i]:
            self.q[i] = self._apply(self.d, i)
            dq = self.d[i] * self.q[i]
        return dq

    @ti.func
    def _direction_and_product(self, n, beta):
        """d ← z + β d over the rows, then q = A d; returns d·q. Called at a kernel's top level its two loops are
        parallel; inside a serial task (``_cg_serial``, ``_cg_matvec_serial``) they are serial."""
        for i in range(n):
            self._direction_row(i, beta)
        dq = 0.0
        for i in range(n):
            dq += self._product_row(i)
        return dq

    @ti.func
    def _update_row(self, i, alpha):
        """p_i += α d_i, r_i −= α q_i, z_i = r_i/D_i; returns (r_i z_i, r_i²) (0 on an unsolved row)."""
        rz, rr = 0.0, 0.0
        if self.solved[i]:
            self.ps.p[i] += alpha * self.d[i]
            self.r[i] -= alpha * self.q[i]
            self.z[i] = self.r[i] / self.diag[i]
            rz, rr = self.r[i] * self.z[i], self.r[i] * self.r[i]
        return rz, rr

    @ti.kernel
    def _cg_init(self, n: ti.i32) -> ti.types.vector(2, float):
        rz, bb = 0.0, 0.0
        for i in range(n):
            a, b = self._init_row(i)
            rz += a
            bb += b
        return ti.Vector([rz, bb])

    @ti.kernel
    def _cg_matvec(self, n: ti.i32, beta: float) -> float:
        """d ← z + β d, then q = A d; returns d·q: the first half of ``_cg_iteration`` alone, whose memory
        bandwidth bench/engine.py measures."""
        return self._direction_and_product(n, beta)

    @ti.kernel
    def _cg_matvec_serial(self, n: ti.i32, beta: float, reps: ti.i32) -> float:
        """``reps`` of the products of :meth:`_cg_serial` (d ← z + β d, then q = A d) in one serial task, as the
        serial solve runs them: without a launch or a thread-pool dispatch each (bench/engine.py, small systems)."""
        dq = 0.0
        ti.loop_config(serialize=True)
        for _ in range(1):
            for _rep in range(reps):
                dq = self._direction_and_product(n, beta)
        return dq

    @ti.kernel
    def _cg_iteration(self, n: ti.i32, beta: float, rz: float, mg: ti.template()) -> ti.types.vector(3, float):
        """One PCG iteration in one launch (a launch costs ≈ 0.25 ms on this VM; the separate kernels took two
        per iteration with Jacobi, five with the multigrid): d ← z + β d, q = A d, α = rz/(d·q), p += α d,
        r −= α q, z = M⁻¹ r (Jacobi, or the multigrid V-cycle where ``mg``: ``mg.in_one_task(n)``); returns
        (d·q, r·z, r·r). A breakdown (d·q ≤ 0) leaves p and r as they were (α = 0)."""
        dq = self._direction_and_product(n, beta)
        alpha = 0.0
        if dq > 0.0:
            alpha = rz / dq
        rz_new, rr = 0.0, 0.0
        for i in range(n):
            a, b = self._update_row(i, alpha)
            rz_new += a
            rr += b
        if ti.static(mg):
            rz_new = self.mg.apply_tasks(n)
        return ti.Vector([dq, rz_new, rr])

    @ti.kernel
    def _cg_serial(self, n: ti.i32, tol: float, max_iter: ti.i32) -> ti.types.vector(2, float):
        """The whole Jacobi-PCG solve (the loop of :meth:`solve`) in one serial task: no kernel launch and no
        thread-pool dispatch per iteration, which cost more than the work itself for small systems
        (SimParams.cg_serial_entries). Returns (iterations, relative residual)."""
        it, rel = 0, 0.0
        ti.loop_config(serialize=True)
        for _ in range(1):  # one serial task: every loop below is nested, so serial too
            rz, bb = 0.0, 0.0
            for i in range(n):
                a, b = self._init_row(i)
                rz += a
                bb += b
            bnorm = ti.max(ti.sqrt(bb), 1e-30)
            beta = 0.0
            while it < max_iter:
                dq = self._direction_and_product(n, beta)
                if dq <= 0.0:
                    break
                alpha = rz / dq
                rz_new, rr = 0.0, 0.0
                for i in range(n):
                    a, b = self._update_row(i, alpha)
                    rz_new += a
                    rr += b
                it += 1
                rel = ti.sqrt(rr) / bnorm
                if rel <= tol:
                    break
                beta = rz_new / rz
                rz = rz_new
        return ti.Vector([ti.cast(it, float), rel])

    def solve(self, dt: float, n: int, gravity) -> None:
        """Assemble (with ρ_i at x^n) and solve the PPE with the wall pressures; p warm-starts from the previous
        step. Systems of at most ``cg_serial_entries`` kernel-neighbour entries run the solve as one serial
        kernel, larger ones as one launch of parallel loops per CG iteration with the scalars on the host.
        Measured on this 2-core VM (2026-12-17, 2 threads, ms per step, serial vs parallel, when the parallel
        iteration took two launches): a 2D sessile drop of 1,160 particles (5.1e4 entries) 10.9 vs 37.7, 2D
        drops of 2e3 / 1e4 / 3e4 particles (9.3e4 / 4.9e5 / 1.5e6 entries) 12.8 vs 28.6, 42 vs 67, 192 vs 202;
        3D drops of 4e3 / 1e4 (8.5e5 / 2.2e6) 59 vs 53, 154 vs 154: a parallel loop's dispatch there costs
        0.1–0.3 ms, three per iteration. Larger systems precondition
        the CG with the aggregation multigrid's V-cycle where ``self.mg`` exists (multigrid.py), else Jacobi."""
        self._assemble(n, dt, gravity)
        self._solve(n)
        if self.wall_share != 1.0 and not self.local_walls:  # one launch fewer per step where it would change nothing
            self._wall_pressures(n)

    @ti.kernel
    def _wall_pressures(self, n: ti.i32):
        """p_w = β_w q_w on the solved WALL rows (module docstring)."""
        for i in range(n):
            if self.solved[i] and self.ps.kind[i] == WALL:
                self.ps.p[i] *= self.wall_share

    def _solve(self, n: int) -> None:
        if self.nb.used <= self.serial_cg_entries:
            it, rel = self._cg_serial(n, self.tol, self.max_iter)
            self.iterations, self.residual, self.method = int(it), float(rel), "serial"
            return
        rz, bb = self._cg_init(n)
        mg = self.mg if self.mg is not None and self.mg.pays(n) else None
        self.method = "multigrid" if mg is not None else "jacobi"
        if mg is not None:
            mg.setup(n)
            rz = mg.apply(n)
        bnorm = max(np.sqrt(bb), 1e-300)
        it, rnorm = 0, np.sqrt(max(rz, 0.0))
        rr, beta = None, 0.0
        fused = mg is not None and mg.in_one_task(n)  # V-cycle inside the iteration's kernel (runs before the test)
        while it < self.max_iter:
            dq, rz_new, rr = self._cg_iteration(n, beta, rz, fused)
            if dq <= 0.0:
                break
            it += 1
            rnorm = np.sqrt(rr)
            if rnorm <= self.tol * bnorm:
                break
            if mg is not None and not fused:
                rz_new = mg.apply(n)
            beta, rz = rz_new / rz, rz_new
        self.iterations = it
        self.residual = float(rnorm / bnorm) if rr is not None else 0.0

    # -- walls and gradient -----------------------------------------------------------------------
    @ti.kernel
    def correct(self, n: ti.i32, dt: float, g: ti.template()):
        """u^{n+1} = u* − Δt ∇p/ρ (symmetric form) for liquid particles; for BODY particles the same acceleration
        from liquid neighbours only is stored in ``a_body`` (velocity untouched). g: the gravity field, for the
        local wall pressure."""
        x, kind, p = ti.static(self.ps.x, self.ps.kind, self.ps.p)
        nb = self.nb
        c = self.mass / self.rho0**2
        for i in range(n):
            if kind[i] == LIQUID:
                acc = ti.Vector.zero(float, self.dim)
                k0, k1 = nb.row(i)
                for k in range(k0, k1):
                    j = nb.nbr[k]
                    r_ij = nb.disp(x[i], x[j])
                    pj = p[j]
                    if ti.static(self.local_walls):
                        if kind[j] == WALL:  # p_w^(i) = β_w p_i + ρ (g − a_w)·(x_w − x_i)
                            pj = self.wall_share * p[i] + self._wall_hydrostatic(j, r_ij, g)
                    acc -= c * (p[i] + pj) * kernels.dw_dr_over_r(r_ij.norm(), self.h, self.a_d) * r_ij
                self.ps.v[i] += dt * acc
            elif kind[i] == BODY:
                acc = ti.Vector.zero(float, self.dim)
                k0, k1 = nb.row(i)
                for k in range(k0, k1):
                    j = nb.nbr[k]
                    if kind[j] == LIQUID:
                        r_ij = nb.disp(x[i], x[j])
                        acc -= c * (p[i] + p[j]) * kernels.dw_dr_over_r(r_ij.norm(), self.h, self.a_d) * r_ij
                self.a_body[i] = acc
