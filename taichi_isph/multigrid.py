"""Aggregation multigrid: a V-cycle preconditioner for the PPE's conjugate gradients (large systems).

Level 1 aggregates the solved particles by blocks of neighbour-list cells whose edge is at least the
kernel support 2h, so that two kernel neighbours lie in the same or in adjacent aggregates: every coarse
matrix is a 3^d stencil on a regular grid of cells. Each further level joins 2^d cells. The coarse
matrices are Galerkin products A_{l+1} = Pᵀ A_l P with piecewise-constant P (unsmoothed aggregation;
Vaněk, Mandel & Brezina 1996, Computing 56, 179; aggregation-based multigrid as a CG preconditioner:
Notay 2010, Electron. Trans. Numer. Anal. 37, 123). They keep the fine matrix's structure: off-diagonals
≤ 0 and row sums ≥ 0 (an M-matrix), so damped Jacobi with ω = 2/3 smooths every level.

One symmetric V-cycle z = M⁻¹ r: ν damped-Jacobi sweeps before and after each coarse correction (the same
ν, so M is symmetric), the correction scaled by ``CORRECTION`` (piecewise-constant prolongation
under-corrects smooth errors; a constant factor keeps M symmetric), and damped-Jacobi sweeps on the
coarsest grid. Every operation is linear and fixed for a solve, so plain PCG applies. Sums over a
coarse cell run in the cell-sorted particle order: the result is deterministic.

Used by ``PressureProjection.solve`` for systems above ``SimParams.cg_serial_entries`` with stored
coefficients: always with ``cg_preconditioner="multigrid"``, with ``"auto"`` (default) once N^(1/d)
particles span ``AUTO_ACROSS`` aggregates. A periodic axis needs an even number of cells on every level but
the coarsest (the grid stops coarsening there otherwise; no hierarchy if the coarsest stays large).

Measured 2026-12-17 (2 threads, Jacobi then multigrid in one process, ms per step): 2D 2e4 156 → 90,
2D 1e5 967 → 420 (CG iterations 140–211 → 27–42), 3D 1e5 1920 → 2086 (no fewer iterations), 3D 3e5
5810 → 5805, 3D 1e6 28,210 → 20,256 (57–68 → 33–41): hence AUTO_ACROSS = 12 (3D 1e5 spans 7.7, 3e5 11.1,
1e6 16.7 aggregates; 2D 1.1e4, the smallest parallel solve, 17.5). The smoothed fine level (ADDITIVE =
False) needs fewer iterations (2D 1e5: 18) but two more products each: 624 ms against 439.
"""

import numpy as np
import taichi as ti

from . import runtime

OMEGA = 2.0 / 3.0      # damped-Jacobi weight (λmax(D⁻¹A) ≤ 2 for these M-matrices)
SWEEPS = 1             # ν: smoothing sweeps before and after each coarse correction
CORRECTION = 1.5       # scale of the coarse-grid correction (measured: 1.3–1.7 alike, 1.0 and 2.0 worse)
COARSEST_SWEEPS = 16   # damped-Jacobi sweeps on the coarsest grid
COARSEST_CELLS = 64    # stop coarsening at this many cells
ADDITIVE = True        # fine level: z = ω D⁻¹ r + P (V-cycle below); False: smoothed (two more products)
SERIAL_CELLS = 30_000  # coarse cycles over at most this many cells (all levels) run as one serial task
AUTO_ACROSS = 12.0     # cg_preconditioner="auto": multigrid once N^(1/d) particles span this many aggregates
# the V-cycle runs inside the CG iteration's kernel up to this many particles (one launch per iteration instead of
# four more, ≈ 0.25 ms each here). Measured 2026-12-17, 2D drops, 2 threads, ms per step, separate vs inside:
# 2.5e4 particles 104 / 95 vs 88 / 87; 5e4 205 / 188 vs 220 / 188; 1e5 406 / 401 vs 424 / 407 (the tasks take
# as long in both, by the kernel profiler; the larger fused kernel loses between them, not understood)
FUSED_MAX_PARTICLES = 50_000


def level_grids(ncell, block: int, periodic, max_cells: int):
    """Cells per axis of every coarse level (level 1 first) for a neighbour grid of ``ncell`` cells and
    level-1 blocks of ``block``^d of them; None where no valid hierarchy exists (a periodic axis that does
    not divide, fewer than 3 cells on a periodic axis, more than ``max_cells`` level-1 cells, or a
    coarsest grid of more than 8 × COARSEST_CELLS cells)."""
    ncell = np.asarray(ncell, int)
    for a, per in enumerate(periodic):
        if per and ncell[a] % block:
            return None
    dims = -(-ncell // block)
    if any(per and dims[a] < 3 for a, per in enumerate(periodic)) or int(np.prod(dims)) > max_cells:
        return None
    grids = [dims]
    while int(np.prod(grids[-1])) > COARSEST_CELLS and np.any(grids[-1] > 2):
        d = grids[-1]
        if any(per and (d[a] % 2 or d[a] // 2 < 3) for a, per in enumerate(periodic)):
            break
        grids.append(-(-d // 2))
    if int(np.prod(grids[-1])) > 8 * COARSEST_CELLS:
        return None  # a periodic axis stopped the coarsening early: the coarsest sweeps would not solve it
    return grids


@ti.data_oriented
class AggregationMultigrid:
    def __init__(self, ppe, grids: list[np.ndarray], block: int, aggregate_edge_dx: float, auto: bool):
        self.ppe, self.nb = ppe, ppe.nb
        d = self.dim = ppe.dim
        self.block = int(block)
        self.aggregate_edge_dx = float(aggregate_edge_dx)  # edge of a level-1 aggregate in particle spacings
        self.auto = bool(auto)
        self.on_cpu = runtime.on_cpu()  # the serial coarse cycle: CPU only
        self.levels = len(grids)  # coarse levels 1..levels, stored at index l − 1
        self.cells = [int(np.prod(g)) for g in grids]
        base = np.concatenate([[0], np.cumsum(self.cells)]).astype(int)
        self.total = int(base[-1])
        self.stencil = 3**d
        self.centre = (self.stencil - 1) // 2
        self.grids = grids
        self.base = ti.field(ti.i32, self.levels + 1)
        self.dims = ti.Vector.field(d, ti.i32, self.levels)
        self.strides = ti.Vector.field(d, ti.i32, self.levels)
        self.base.from_numpy(base.astype(np.int32))
        self.dims.from_numpy(np.asarray(grids, np.int32))
        self.strides.from_numpy(np.asarray([np.cumprod([1, *g[:-1]]) for g in grids], np.int32))
        self.A = ti.field(float, (self.total, self.stencil))
        self.f = ti.field(float, self.total)
        self.x = ti.field(float, self.total)
        self.res = ti.field(float, self.total)
        cap = ppe.ps.capacity
        self.agg = ti.field(ti.i32, cap)  # level-1 cell of each particle
        self.aggc = ti.Vector.field(d, ti.i32, cap)  # and its grid coordinates
        self.t = ti.field(float, cap)     # fine-level residual of the smoother

    @staticmethod
    def build(ppe, params):
        """The hierarchy for this PPE, or None where none is valid (see ``level_grids``)."""
        nb = ppe.nb
        if params.cg_preconditioner == "jacobi" or not ppe.stored:
            return None
        edge = (np.asarray(params.domain_hi, float) - np.asarray(params.domain_lo, float)) / nb.ncell_np
        # level-1 aggregates: blocks of reach^d cells, each ≥ the walk's radius ≥ 2h across (r_c: 6 dx)
        block = nb.reach
        grids = level_grids(nb.ncell_np, block, nb.periodic, max_cells=max(ppe.ps.capacity, 64))
        if grids is None:
            return None
        return AggregationMultigrid(ppe, grids, block, block * float(edge.min()) / params.dx,
                                    auto=params.cg_preconditioner == "auto")

    def pays(self, n: int) -> bool:
        """Whether to precondition a system of n particles with the V-cycle: always when asked for
        ("multigrid"); with "auto" once N^(1/d) particles span AUTO_ACROSS aggregates (Jacobi-PCG needs
        iterations ∝ the liquid's diameter, the V-cycle far fewer, at a set-up cost of a few products)."""
        return not self.auto or n ** (1.0 / self.dim) / self.aggregate_edge_dx >= AUTO_ACROSS

    # -- grid helpers -----------------------------------------------------------------------------
    @ti.func
    def coords(self, lvl, lin):
        c = ti.Vector.zero(ti.i32, self.dim)
        for a in ti.static(range(self.dim)):
            c[a] = (lin // self.strides[lvl][a]) % self.dims[lvl][a]
        return c

    @ti.func
    def linear(self, lvl, c):
        k = 0
        for a in ti.static(range(self.dim)):
            k += c[a] * self.strides[lvl][a]
        return k

    @ti.func
    def shifted(self, lvl, c, s):
        """(cell c moved by stencil offset s, inside?) with periodic wrap."""
        cj = c
        inside = True
        q = s
        for a in ti.static(range(self.dim)):
            cj[a] += q % 3 - 1
            q //= 3
            if ti.static(self.nb.periodic[a]):
                cj[a] = (cj[a] + self.dims[lvl][a]) % self.dims[lvl][a]
            elif cj[a] < 0 or cj[a] >= self.dims[lvl][a]:
                inside = False
        return cj, inside

    @ti.func
    def offset_index(self, lvl, ci, cj):
        """Stencil index of cell cj seen from cell ci (adjacent, wrapped on periodic axes)."""
        s, w = 0, 1
        for a in ti.static(range(self.dim)):
            dlt = cj[a] - ci[a]
            if ti.static(self.nb.periodic[a]):
                if dlt > 1:
                    dlt -= self.dims[lvl][a]
                elif dlt < -1:
                    dlt += self.dims[lvl][a]
            s += (dlt + 1) * w
            w *= 3
        return s

    @ti.func
    def _child(self, lvl, cJ, o):
        """(the o-th of the 2^d cells of level lvl inside cell cJ of level lvl + 1, inside the grid?)."""
        ci, ok, q = cJ * 2, True, o
        for a in ti.static(range(self.dim)):
            ci[a] += q % 2
            q //= 2
            if ci[a] >= self.dims[lvl][a]:
                ok = False
        return ci, ok

    @ti.func
    def product(self, lvl, src: ti.template(), I):
        """(A_l src)_I on level lvl (index lvl − 1 in the fields)."""
        b = self.base[lvl]
        c = self.coords(lvl, I)
        acc = 0.0
        for s in range(self.stencil):
            a_s = self.A[b + I, s]
            if a_s != 0.0:
                cj, inside = self.shifted(lvl, c, s)
                if inside:
                    acc += a_s * src[b + self.linear(lvl, cj)]
        return acc

    # -- set-up once per step ---------------------------------------------------------------------
    @ti.func
    def _block_cell(self, c, o):
        """(the o-th neighbour-list cell of level-1 cell c, inside the neighbour grid?)."""
        cc, ok, q = c * self.block, True, o
        for a in ti.static(range(self.dim)):
            cc[a] += q % self.block
            q //= self.block
            if cc[a] >= self.nb.ncell[a]:
                ok = False
        return cc, ok

    @ti.kernel
    def _setup_fine(self, n: ti.i32):
        """agg[i], aggc[i] and the level-1 Galerkin matrix from the stored B_ij, in cell-sorted order."""
        nb, ppe = self.nb, self.ppe
        for t in range(self.total):
            for s in range(self.stencil):
                self.A[t, s] = 0.0
        for I in range(self.cells[0]):
            c = self.coords(0, I)
            for o in range(self.block**self.dim):
                cc, ok = self._block_cell(c, o)
                if ok:
                    lin = nb.linear(cc)
                    for k in range(nb.cell_start[lin], nb.cell_start[lin + 1]):
                        self.agg[nb.sorted[k]] = I
                        self.aggc[nb.sorted[k]] = c
        for I in range(self.cells[0]):
            c = self.coords(0, I)
            diag = 0.0
            row = ti.Vector.zero(float, 3**self.dim)
            for o in range(self.block**self.dim):
                cc, ok = self._block_cell(c, o)
                if ok:
                    lin = nb.linear(cc)
                    for kk in range(nb.cell_start[lin], nb.cell_start[lin + 1]):
                        i = nb.sorted[kk]
                        if ppe.solved[i]:
                            diag += ppe.diag[i]
                            k0, k1 = nb.row(i)
                            for k in range(k0, k1):
                                j = nb.nbr[k]
                                if ppe.solved[j]:
                                    row[self.offset_index(0, c, self.aggc[j])] -= ppe.B[k]
            row[self.centre] += diag
            for s in ti.static(range(3**self.dim)):
                self.A[I, s] = row[s]

    @ti.kernel
    def _setup_coarse(self, lvl: ti.i32):
        """A_lvl = Pᵀ A_{lvl−1} P over the 2^d children of each cell (fields indexed lvl − 1 ... here lvl is
        the field index of the coarse level, ≥ 1)."""
        bf, bc = self.base[lvl - 1], self.base[lvl]
        for J in range(self.base[lvl + 1] - bc):
            cJ = self.coords(lvl, J)
            for o in range(2**self.dim):
                ci, ok = self._child(lvl - 1, cJ, o)
                if ok:
                    I = self.linear(lvl - 1, ci)
                    for s in range(self.stencil):
                        a_s = self.A[bf + I, s]
                        if a_s != 0.0:
                            cj, inside = self.shifted(lvl - 1, ci, s)
                            if inside:
                                parent = cj // 2
                                self.A[bc + J, self.offset_index(lvl, cJ, parent)] += a_s

    def setup(self, n: int) -> None:
        self._setup_fine(n)
        for lvl in range(1, self.levels):
            self._setup_coarse(lvl)

    # -- the V-cycle --------------------------------------------------------------------------------
    @ti.func
    def _restrict_fine(self, I, src: ti.template()):
        """f_1[I] = Σ_{i in cell I} src_i (src = 0 on unsolved particles)."""
        nb = self.nb
        c = self.coords(0, I)
        acc = 0.0
        for o in range(self.block**self.dim):
            cc, ok = self._block_cell(c, o)
            if ok:
                lin = nb.linear(cc)
                for kk in range(nb.cell_start[lin], nb.cell_start[lin + 1]):
                    acc += src[nb.sorted[kk]]
        self.f[I] = acc

    @ti.func
    def _fine_residual(self, n):
        """t = r − A z on the solved particles (the PPE's own product)."""
        ppe = self.ppe
        for i in range(n):
            if ppe.solved[i]:
                self.t[i] = ppe.r[i] - ppe._apply(ppe.z, i)

    @ti.func
    def _fine_update(self, n):
        ppe = self.ppe
        for i in range(n):
            if ppe.solved[i]:
                ppe.z[i] += OMEGA * self.t[i] / ppe.diag[i]

    @ti.kernel
    def _fine_down(self, n: ti.i32):
        """z = ν damped-Jacobi sweeps on A z = r from z = 0; t = r − A z; f_1 = Pᵀ t."""
        ppe = self.ppe
        for i in range(n):
            self.t[i] = 0.0
            ppe.z[i] = OMEGA * ppe.r[i] / ppe.diag[i] if ppe.solved[i] else 0.0
        for _ in ti.static(range(SWEEPS - 1)):
            self._fine_residual(n)
            self._fine_update(n)
        self._fine_residual(n)
        for I in range(self.cells[0]):
            self._restrict_fine(I, self.t)

    # coarse levels: each pass is a ti.func, run as parallel loops (one kernel per level) on large grids,
    # or nested in one serial task for the whole cycle on small ones (SERIAL_CELLS: a parallel loop's
    # dispatch costs 0.1–0.3 ms on a small VM, more than a small level's work)
    @ti.func
    def _down_body(self, lvl):
        """On level lvl (field index): x = ν sweeps from 0; res = f − A x; f_{lvl+1} = Pᵀ res."""
        b = self.base[lvl]
        self._sweep_from_zero(lvl)
        for _ in ti.static(range(SWEEPS - 1)):
            self._sweep_residual(lvl)
            self._sweep_update(lvl)
        self._sweep_residual(lvl)
        bc = self.base[lvl + 1]
        for J in range(self.base[lvl + 2] - bc):
            cJ = self.coords(lvl + 1, J)
            acc = 0.0
            for o in range(2**self.dim):
                ci, ok = self._child(lvl, cJ, o)
                if ok:
                    acc += self.res[b + self.linear(lvl, ci)]
            self.f[bc + J] = acc

    @ti.func
    def _sweep_from_zero(self, lvl):
        """The first damped-Jacobi sweep from x = 0: x = ω f / diag (0 on an empty cell)."""
        b = self.base[lvl]
        for I in range(self.base[lvl + 1] - b):
            dg = self.A[b + I, self.centre]
            self.x[b + I] = OMEGA * self.f[b + I] / dg if dg > 0.0 else 0.0

    @ti.func
    def _sweep_residual(self, lvl):
        b = self.base[lvl]
        for I in range(self.base[lvl + 1] - b):
            self.res[b + I] = self.f[b + I] - self.product(lvl, self.x, I)

    @ti.func
    def _sweep_update(self, lvl):
        b = self.base[lvl]
        for I in range(self.base[lvl + 1] - b):
            dg = self.A[b + I, self.centre]
            if dg > 0.0:
                self.x[b + I] += OMEGA * self.res[b + I] / dg

    @ti.func
    def _coarsest_body(self, lvl):
        """Damped-Jacobi sweeps from 0 on the coarsest grid (≤ 8 × COARSEST_CELLS cells)."""
        self._sweep_from_zero(lvl)
        for _sweep in range(COARSEST_SWEEPS - 1):
            self._sweep_residual(lvl)
            self._sweep_update(lvl)

    @ti.func
    def _up_body(self, lvl):
        """x_lvl += CORRECTION · P x_{lvl+1}; then ν damped-Jacobi sweeps."""
        b, bc = self.base[lvl], self.base[lvl + 1]
        for I in range(bc - b):
            c = self.coords(lvl, I)
            self.x[b + I] += CORRECTION * self.x[bc + self.linear(lvl + 1, c // 2)]
        for _ in ti.static(range(SWEEPS)):
            self._sweep_residual(lvl)
            self._sweep_update(lvl)

    @ti.kernel
    def _down(self, lvl: ti.i32):
        self._down_body(lvl)

    @ti.kernel
    def _coarsest(self, lvl: ti.i32):
        ti.loop_config(serialize=True)
        for _ in range(1):
            self._coarsest_body(lvl)

    @ti.kernel
    def _up(self, lvl: ti.i32):
        self._up_body(lvl)

    @ti.kernel
    def _coarse_serial(self, last: ti.i32):
        self._coarse_serial_task(last)

    @ti.func
    def _coarse_serial_task(self, last):
        """The whole coarse cycle (level 1 to ``last`` and back) in one serial task."""
        ti.loop_config(serialize=True)
        for _ in range(1):
            for lvl in range(last):
                self._down_body(lvl)
            self._coarsest_body(last)
            for k in range(last):
                self._up_body(last - 1 - k)

    @ti.kernel
    def _fine_up(self, n: ti.i32) -> float:
        """z += CORRECTION · P x_1; ν damped-Jacobi sweeps; returns r·z."""
        ppe = self.ppe
        for i in range(n):
            if ppe.solved[i]:
                ppe.z[i] += CORRECTION * self.x[self.agg[i]]
        for _ in ti.static(range(SWEEPS - 1)):
            self._fine_residual(n)
            self._fine_update(n)
        self._fine_residual(n)
        rz = 0.0
        for i in range(n):
            if ppe.solved[i]:
                ppe.z[i] += OMEGA * self.t[i] / ppe.diag[i]
                rz += ppe.r[i] * ppe.z[i]
        return rz

    @ti.kernel
    def _fine_restrict(self):
        self._fine_restrict_loop()

    @ti.func
    def _fine_restrict_loop(self):
        """Additive form: f_1 = Pᵀ r."""
        for I in range(self.cells[0]):
            self._restrict_fine(I, self.ppe.r)

    @ti.kernel
    def _fine_add(self, n: ti.i32) -> float:
        return self._fine_add_loop(n)

    @ti.func
    def _fine_add_loop(self, n):
        """Additive form: z = ω D⁻¹ r + CORRECTION · P x_1; returns r·z."""
        ppe = self.ppe
        rz = 0.0
        for i in range(n):
            if ppe.solved[i]:
                ppe.z[i] = OMEGA * ppe.r[i] / ppe.diag[i] + CORRECTION * self.x[self.agg[i]]
                rz += ppe.r[i] * ppe.z[i]
        return rz

    def in_one_task(self, n: int) -> bool:
        """Whether to run the whole application inside the CG iteration's kernel (``apply_tasks``): additive,
        coarse cycle serial, and at most FUSED_MAX_PARTICLES particles, where the four launches it saves per
        iteration outweigh the work (see FUSED_MAX_PARTICLES)."""
        return ADDITIVE and self.serial_coarse and n <= FUSED_MAX_PARTICLES

    @property
    def serial_coarse(self) -> bool:
        return self.on_cpu and self.total <= SERIAL_CELLS

    @ti.func
    def apply_tasks(self, n):
        """z = M⁻¹ r inside a kernel (where ``in_one_task``): restriction, serial coarse cycle, prolongation and
        the fine smoothing as consecutive top-level tasks; returns r·z."""
        self._fine_restrict_loop()
        self._coarse_serial_task(self.levels - 1)
        return self._fine_add_loop(n)

    def apply(self, n: int) -> float:
        """z = M⁻¹ r (the PPE's r and z fields); returns r·z."""
        if ADDITIVE:
            self._fine_restrict()
            self._coarse_cycle()
            return self._fine_add(n)
        self._fine_down(n)
        self._coarse_cycle()
        return self._fine_up(n)

    def _coarse_cycle(self) -> None:
        """The V-cycle below the particles: level 1 down to the coarsest and back (x_1 from f_1)."""
        last = self.levels - 1
        if self.serial_coarse:
            self._coarse_serial(last)
            return
        for lvl in range(last):
            self._down(lvl)
        self._coarsest(last)
        for lvl in range(last - 1, -1, -1):
            self._up(lvl)
