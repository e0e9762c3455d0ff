"""Cell-list neighbour search by counting sort, periodic in any chosen axes.

The cell edge is ≥ radius/reach, with radius the largest interaction range (r_c of the pairwise
force), so every neighbour lies in the (2 reach + 1)^d surrounding cells, walked as (2 reach + 1)^(d−1)
runs of consecutive cells along axis 0 (``segment``), each run trimmed to the cells that the ball around the
particle reaches. The candidates fall with reach: 3D 27 r_c³ (reach 1), 10.5 r_c³ (2), 8.0 r_c³ (3); 2D 9,
5.4, 4.6 r_c² (trimmed by the cell's worst case instead of the particle's position, as until 2026-12-17 late:
3D 15.6 and 11.5, 2D 6.25 and 5.4). Measured (2 threads, kernel profiler or ms per step): in 3D reach 2 made the
step at 1e5 particles 16 % faster than reach 1 (2026-12-14, cell by cell), and reach 3 in runs the walk 5–12 %
and the step ≈ 6 % faster than reach 2 (2026-12-17, 9.3e3 and 4.4e4 particles); in 2D, cell by cell, reach 2
was 12 % slower than 1 (25 loop starts instead of 9), but in runs (5 instead of 3) its walk is ≈ 15 % faster
(2026-12-17, 6.4e3 and 4e4 particles). So the Simulation walks reach 3 in 3D and 2 in 2D, or a coarser grid
where that one would exceed ``simulation.MAX_CELLS_PER_PARTICLE`` (a sparse domain, e.g. the wet collision's
box around two grain shells). Positions outside the grid box on a non-periodic axis are clamped into the
edge cells: clamping is 1-Lipschitz on the cell index, so the search and the runs' trimming stay exact.
Each step the neighbours inside the kernel support 2h are listed once and reused by every
kernel-weighted pair loop, including every CG iteration. The lists are stored compressed (CSR): row i
holds ``nn_kernel[i]`` entries from ``row_start[i]`` on, its room sized by the previous step's count plus a
small slack, so that one pass fills them; a row that outgrew its room makes the pass repeat with this
step's counts. Measured against one padded row of fixed capacity per particle (2026-12-17, 2 threads, the
PPE matrix–vector product over the same lists): 3D 1e4 5.4 → 1.2 ms, 3D 1e5 53 → 14 ms, 2D 1e4 0.56 →
0.34 ms; the padded rows do not stream (each row is a short run between gaps). The store also needs
30 % less memory: 309 entries per particle in 3D instead of 444 (the padded rows held 60 % headroom
each; the CSR store holds 10 % on the mean plus the slack).
The pairwise force, whose range r_c is wider (3.4× as many partners in 3D) but which is summed once per
step, is not listed (storing its partners cost 5.9 KB per particle in 3D, 60 % of the engine's memory): it
is summed in the same walk of the cells that builds the lists (``build(x, n, pair)``), one walk instead of
two, from a copy of the positions in cell order (``x_sorted``) that its loop reads contiguously.
On the CPU the scatter is serialised so that the lists, and therefore every sum, are deterministic
(bit-identical restarts). The prefix sums (cell starts, row starts) are two-level (blocks of SCAN_BLOCK), so
that on a GPU no loop over all cells or particles runs on a single thread.
"""

import math

import numpy as np
import taichi as ti

SCAN_BLOCK = 1024  # entries per block of the two-level prefix sums


@ti.data_oriented
class NeighbourList:
    def __init__(self, dim: int, capacity: int, lo, hi, periodic, radius: float, kernel_radius: float,
                 neighbour_capacity: int, deterministic: bool, reach: int = 2):
        """``radius``: the widest pair range walked through the cells; ``kernel_radius``: the range of the
        stored lists, ≤ radius; ``neighbour_capacity``: list entries per particle (on the mean over
        particles: the store holds capacity × neighbour_capacity); ``reach``: cells per radius."""
        self.dim = dim
        self.radius = float(radius)
        self.kernel_radius = float(kernel_radius)
        self.deterministic = bool(deterministic)
        self.periodic = tuple(bool(p) for p in periodic)
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        length = hi - lo
        if reach not in (1, 2, 3):
            raise ValueError(f"reach={reach} not allowed; allowed: 1, 2 or 3 cells per interaction radius")
        self.reach = int(reach)
        # runs of cells walked around a particle's own: one per row along axis 0, two where axis 0 wraps
        self.runs_per_row = 2 if self.periodic[0] else 1
        self.n_segments = self.runs_per_row * (2 * self.reach + 1) ** (dim - 1)
        ncell = self.grid_shape(lo, hi, radius, reach, self.periodic)
        for a in range(dim):
            if self.periodic[a] and ncell[a] < 2 * reach + 1:
                raise ValueError(
                    f"periodic axis {a}: domain length {length[a]:.3g} m holds {ncell[a]} cells of "
                    f"{radius / reach:.3g} m; allowed: >= {2 * reach + 1} cells (length >= "
                    f"{(2 * reach + 1) / reach:g} x interaction radius {radius:.3g} m)")
        if np.prod(ncell.astype(float)) > 2.0e8:
            raise ValueError(f"cell grid {ncell.tolist()} too large; allowed: <= 2e8 cells (shrink the domain)")
        self.ncell_np = ncell
        self.lo = ti.Vector(lo.tolist())
        self.length = ti.Vector(length.tolist())
        self.cell = ti.Vector((length / ncell).tolist())
        self.ncell = ti.Vector(ncell.tolist())
        self.per = ti.Vector([1 if p else 0 for p in self.periodic])
        strides = np.cumprod([1] + ncell.tolist()[:-1])
        self.stride = ti.Vector(strides.tolist())
        total = int(np.prod(ncell))
        self.total_cells = total
        if not 0.0 < self.kernel_radius <= self.radius:
            raise ValueError(
                f"kernel_radius={kernel_radius} not allowed; allowed: 0 < kernel_radius <= radius={radius}")
        if neighbour_capacity < 1:
            raise ValueError(f"neighbour_capacity={neighbour_capacity} not allowed; allowed: >= 1")
        self.neighbour_capacity = int(neighbour_capacity)
        self.entries = int(capacity) * self.neighbour_capacity  # CSR store size
        # room per row beyond the previous step's count (a count changes by a few per step: |u| Δt ≤ h/4)
        self.slack = max(4, math.ceil(0.04 * self.neighbour_capacity))
        self.repeats = 0  # fill passes repeated because a row outgrew its room (diagnostics)
        self.used = 0  # entries the rows of the last build occupy (their room)

        self.cell_count = ti.field(ti.i32, total)
        self.cell_start = ti.field(ti.i32, total + 1)
        self.cell_fill = ti.field(ti.i32, total)
        self.particle_cell = ti.field(ti.i32, capacity)
        self.sorted = ti.field(ti.i32, capacity)
        # positions in cell order, one contiguous array per axis (SoA: the pair loop's loads stream and vectorise;
        # measured on runs of 48 candidates, 2 threads: 0.90 ns per candidate, 1.06 with the array of structures)
        self.x_sorted = ti.Vector.field(dim, float, capacity, layout=ti.Layout.SOA)
        self.row_start = ti.field(ti.i32, capacity + 1)
        self.nn_kernel = ti.field(ti.i32, capacity)  # row i: nbr[row_start[i] : row_start[i] + nn_kernel[i]]
        # the room each row is planned with at the next build (plus the slack): its count, or for a solid row left
        # empty (``_lists``) the room of a full one, so that it fills in one pass when the liquid reaches it
        self.room = ti.field(ti.i32, capacity)
        self.nbr = ti.field(ti.i32, self.entries)
        self.max_count = ti.field(ti.i32, ())
        self.cell_sources = ti.field(ti.i32, total)  # per cell: the pair's sources in it (``_lists``, solid rows)
        self.source_start = ti.field(ti.i32, total + 1)
        blocks = max(capacity, total) // SCAN_BLOCK + 2
        self.block_sum = ti.field(ti.i32, blocks)  # scratch of the two-level scan (_scan_into)
        self.block_start = ti.field(ti.i32, blocks + 1)

    @staticmethod
    def grid_shape(lo, hi, radius: float, reach: int, periodic=None) -> np.ndarray:
        """Cells per axis, each of edge ≥ radius/reach, in the box [lo, hi]. A periodic axis holds a multiple
        of ``reach`` cells (when it holds more than 2 reach + 1), so that blocks of ``reach`` cells, ≈ radius
        across, tile it: the multigrid's level-1 aggregates (multigrid.py) need that on a periodic axis."""
        length = np.asarray(hi, float) - np.asarray(lo, float)
        ncell = np.maximum(np.floor(length / (radius / reach)).astype(int), 1)
        for a, per in enumerate(periodic or ()):
            if per and ncell[a] > 2 * reach + 1:
                ncell[a] -= ncell[a] % reach
        return ncell

    @staticmethod
    def grid_cells(lo, hi, radius: float, reach: int) -> int:
        """Number of cells of that grid."""
        return int(np.prod(NeighbourList.grid_shape(lo, hi, radius, reach).astype(float)))

    # -- geometry ---------------------------------------------------------------------------------
    @ti.func
    def disp(self, xi, xj):
        """Minimum-image displacement x_i − x_j."""
        d = xi - xj
        for a in ti.static(range(self.dim)):
            if ti.static(self.periodic[a]):
                d[a] -= self.length[a] * ti.round(d[a] / self.length[a])
        return d

    @ti.func
    def disp_to_slot(self, xi, s):
        """Minimum-image displacement x_i − x_j for the particle j = sorted[s], read from the cell-ordered copy
        ``x_sorted`` (contiguous along a run of cells: the walk's loads stream and its pair sums vectorise)."""
        return self.disp(xi, self.x_sorted[s])

    @ti.func
    def _in_cells(self, x):
        """x in units of cells from the grid's lower corner, periodic axes wrapped into the grid."""
        s = ti.Vector.zero(float, self.dim)
        for a in ti.static(range(self.dim)):
            s[a] = (x[a] - self.lo[a]) / self.cell[a]
            if ti.static(self.periodic[a]):
                s[a] -= ti.floor(s[a] / self.ncell[a]) * self.ncell[a]
        return s

    @ti.func
    def _cell_at(self, s):
        """The cell holding the position ``s`` (in cells); positions outside the grid clamp into its edge cells."""
        c = ti.Vector.zero(ti.i32, self.dim)
        for a in ti.static(range(self.dim)):
            c[a] = ti.min(ti.max(ti.cast(ti.floor(s[a]), ti.i32), 0), self.ncell[a] - 1)
        return c

    @ti.func
    def cell_of(self, x):
        return self._cell_at(self._in_cells(x))

    @ti.func
    def locate(self, x):
        """(cell, position inside it): the cell of ``x`` and its offset from the cell's lower corner in cells,
        clamped to [0, 1] (a position clamped into an edge cell counts as on the cell's face: the distances to
        other cells it gives are never larger than the true ones, so the trimming of ``segment`` stays exact)."""
        s = self._in_cells(x)
        c = self._cell_at(s)
        f = ti.Vector.zero(float, self.dim)
        for a in ti.static(range(self.dim)):
            f[a] = ti.min(ti.max(s[a] - c[a], 0.0), 1.0)
        return c, f

    @ti.func
    def linear(self, c):
        k = 0
        for a in ti.static(range(self.dim)):
            k += c[a] * self.stride[a]
        return k

    # -- build ------------------------------------------------------------------------------------
    @ti.kernel
    def _sort(self, x: ti.template(), n: ti.i32, slack: ti.i32) -> ti.i32:
        """The counting sort of the particles by cell (``sorted``, ``cell_start``), then the row starts of the
        lists from the last counts; returns the entries the rows need. One kernel, one launch: its top-level
        loops run in order, and a Python launch costs ≈ 0.15 ms on this VM, more than a small system's sort."""
        self.max_count[None] = 0
        for c in range(self.total_cells):
            self.cell_count[c] = 0
        for i in range(n):
            c = self.linear(self.cell_of(x[i]))
            self.particle_cell[i] = c
            ti.atomic_add(self.cell_count[c], 1)
        self._scan_into(self.cell_count, 0, self.cell_start, self.total_cells)
        for c in range(self.total_cells):
            self.cell_fill[c] = self.cell_start[c]
        if ti.static(self.deterministic):
            ti.loop_config(serialize=True)  # serial scatter: the same order every run, bit-identical sums
            for i in range(n):
                c = self.particle_cell[i]
                self.sorted[self.cell_fill[c]] = i
                self.cell_fill[c] += 1
        else:
            for i in range(n):
                c = self.particle_cell[i]
                slot = ti.atomic_add(self.cell_fill[c], 1)
                self.sorted[slot] = i
        for s in range(n):
            self.x_sorted[s] = x[self.sorted[s]]
        return self._scan_into(self.room, slack, self.row_start, n)

    @ti.func
    def _scan_into(self, count: ti.template(), add, start: ti.template(), m):
        """Exclusive scan start[k] = Σ_{l<k} (count[l] + add) for k ≤ m; returns start[m]. Two levels: the
        sums of blocks of SCAN_BLOCK entries in parallel, their offsets in one serial pass, then each block's
        prefix in parallel: O(m/SCAN_BLOCK + SCAN_BLOCK) sequential steps on any arch, where a serial scan
        would run m steps on one GPU thread. Integer sums: the same result as a serial scan."""
        nblk = (m + SCAN_BLOCK - 1) // SCAN_BLOCK
        for b in range(nblk):
            s = 0
            for k in range(b * SCAN_BLOCK, ti.min(m, (b + 1) * SCAN_BLOCK)):
                s += count[k] + add
            self.block_sum[b] = s
        self.block_start[0] = 0
        ti.loop_config(serialize=True)
        for b in range(nblk):
            self.block_start[b + 1] = self.block_start[b] + self.block_sum[b]
        for b in range(nblk):
            s = self.block_start[b]
            for k in range(b * SCAN_BLOCK, ti.min(m, (b + 1) * SCAN_BLOCK)):
                start[k] = s
                s += count[k] + add
        start[m] = self.block_start[nblk]
        return start[m]

    @ti.func
    def segment(self, ci, fi, k, radius):
        """[start, end) in ``sorted`` of the k-th run of cells around a particle in cell ``ci`` at ``fi`` inside
        it (``locate``) that can hold a neighbour within ``radius`` (≤ self.radius),
        k in range(self.n_segments). The cells around ``ci`` form (2 reach + 1)^(d−1) rows along
        axis 0, whose cells are consecutive in ``sorted`` (stride 1): each row is one run, or on a periodic axis 0
        two (k even: the first, k odd: the second, empty when the row does not wrap). Each row is trimmed to the
        cells that the ball of ``radius`` around the particle reaches: a row d_⊥ away from it (its
        distance across the other axes) keeps the cells that meet [x − w, x + w], w = √(radius² − d_⊥²), along
        axis 0, and a row with d_⊥ ≥ radius is skipped. Exact (every neighbour's cell is kept; a relative margin
        of 1e-4 on the radius covers rounding, f32 included), and the kept cells are visited in the order of a walk
        of the (2 reach + 1)^d cells one by one, so every sum is the same to the bit. Candidates (lattice, mean over
        positions in the cell): 3D reach 3 8.0 r_c³ (the cells of a row of offsets d, trimmed by the cell's
        worst case, held 11.5 r_c³), 2D reach 2 5.4 r_c² (6.25). A runtime loop, not unrolled: 125 copies of a
        pair loop (reach 2 in 3D) take LLVM minutes to compile."""
        base, d2, inside = self.row_of(ci, fi, k)
        return self.trim(ci, fi, k, base, d2, inside, radius)

    @ti.func
    def row_of(self, ci, fi, k):
        """The k-th run's row of cells (``segment``): the linear index of its cell at axis-0 index 0, its squared
        distance d_⊥² [m²] from the particle across axes 1..d−1, and whether it lies on the grid. A walk that trims
        one row to two radii (``_lists``) computes it once."""
        w_cells = 2 * self.reach + 1
        row = k // self.runs_per_row
        cj = ci
        inside = True
        q = row
        d2 = 0.0  # squared distance from the particle to the row across axes 1..d−1 [m²]
        for a in ti.static(range(1, self.dim)):
            off = q % w_cells - self.reach
            q //= w_cells
            cj[a] += off
            gap = 0.0  # in cells: the row's cells span [off, off + 1) about the particle's cell corner
            if off > 0:
                gap = off - fi[a]
            elif off < 0:
                gap = fi[a] - (off + 1)
            d2 += (gap * self.cell[a]) ** 2
            if ti.static(self.periodic[a]):
                cj[a] = (cj[a] + self.ncell[a]) % self.ncell[a]
            elif cj[a] < 0 or cj[a] >= self.ncell[a]:
                inside = False
        cj[0] = 0
        return self.linear(cj), d2, inside

    @ti.func
    def trim(self, ci, fi, k, base, d2, inside, radius):
        """[start, end) of the k-th run (row ``row_of``: base, d2, inside) trimmed to ``radius`` (``segment``)."""
        a, b, inside = self.trim_cells(ci, fi, k, base, d2, inside, radius)
        start, end = 0, 0
        if inside:  # the particle's own column along axis 0 is always kept
            start, end = self.cell_start[a], self.cell_start[b]
        return start, end

    @ti.func
    def trim_cells(self, ci, fi, k, base, d2, inside, radius):
        """The cells [a, b) (linear indices, consecutive) of the k-th run trimmed to ``radius``, and whether the
        run holds any (``trim`` maps them to slots of ``sorted``)."""
        second = k % self.runs_per_row
        r_walk = radius * (1.0 + 1e-4)
        lo, hi = ci[0], ci[0]
        if d2 >= r_walk * r_walk:
            inside = False
        else:
            w = ti.sqrt(r_walk * r_walk - d2) / self.cell[0]
            lo = ci[0] + ti.max(ti.cast(ti.floor(fi[0] - w), ti.i32), -self.reach)  # cells [lo, hi] along axis 0
            hi = ci[0] + ti.min(ti.cast(ti.floor(fi[0] + w), ti.i32), self.reach)
        n0 = self.ncell[0]
        if ti.static(self.periodic[0]):
            if lo < 0:  # wraps below: [lo + n0, n0 − 1], then [0, hi]
                if second == 0:
                    lo, hi = lo + n0, n0 - 1
                else:
                    lo = 0
            elif hi >= n0:  # wraps above: [lo, n0 − 1], then [0, hi − n0]
                if second == 0:
                    hi = n0 - 1
                else:
                    lo, hi = 0, hi - n0
            elif second == 1:
                inside = False
        else:
            lo, hi = ti.max(lo, 0), ti.min(hi, n0 - 1)
        return base + lo, base + hi + 1, inside

    @ti.func
    def row(self, i):
        """[start, end) in ``nbr`` of particle i's kernel neighbours: ``k0, k1 = row(i)``, then j = nbr[k]."""
        start = self.row_start[i]
        return start, start + self.nn_kernel[i]

    @ti.kernel
    def _plan(self, n: ti.i32, slack: ti.i32) -> ti.i32:
        """Row starts from the rooms in ``room`` plus ``slack`` each; returns the entries needed."""
        return self._scan_into(self.room, slack, self.row_start, n)

    @ti.kernel
    def _lists(self, x: ti.template(), n: ti.i32, fill: ti.template(), summed: ti.template(),
               pair: ti.template()) -> ti.i32:
        """One pass over the neighbouring cells: the neighbours inside the kernel radius, written into each
        row's room (``fill``) or only counted; ``nn_kernel`` gets the count; returns the number of rows whose
        count exceeded their room (0 when only counting). ``summed``: also a pair sum by ``pair`` over the
        wider range ``pair.range`` (the pairwise force, capillary.PairwiseForce: one walk of the cells instead
        of two). Each run of cells is walked twice: trimmed to ``radius`` for the pair sum, a loop whose loads
        are contiguous (``x_sorted``, the pair's own data in cell order) and whose masked sum LLVM vectorises,
        then trimmed to ``kernel_radius`` for the lists, whose writes at a running count do not vectorise. The
        lists are those of one loop over the runs: the same entries in the same order. Measured (2026-12-18, this
        kernel alone, 2 threads, a drop jittered by ±0.15 dx and sorted by cell): one loop for both, reading x[j]
        through ``sorted``, 3D 9.3e3 particles 38.1–38.4 ms, 2D 6.4e3 3.7–4.6 ms; the two loops 25.7–25.9 and
        2.4–3.3 ms; the row computed once for both trims (``row_of``) 24.3 and 2.3–3.3 ms. Neither loop branches on
        the distance: in a disordered packing whether a candidate is in range is a coin toss that the CPU
        mispredicts (2026-12-17, one loop for both: 50.6 / 53.1 ms with branches, 41.4 / 44.0 ms without).
        With ``summed``, a *solid* row (``pair.is_source_row(i)`` false: a wall or grain particle) is summed only
        where a source (``pair.is_source``: a liquid particle) lies in the cells its pair walk would visit and
        ``pair.acts_on(i)`` (not for a fixed wall, whose force nothing reads), and listed only where a source lies
        in the cells of its kernel-radius walk; else its sum is 0 and its row empty (nn_kernel 0). The test reads
        the cells' source counts (``source_start``), not a particle. Exact: solid–solid pairs carry no pairwise
        force, and every reader of a solid row uses only its liquid neighbours (PPE wall rows, B = 0 between
        solids; viscosity; the grain's pressure force), except the solid's kernel density, which is output only
        (pressure.py). In the wetting and grain cases most particles are solid and far from the liquid."""
        rk2 = self.kernel_radius * self.kernel_radius
        outgrown = 0
        if ti.static(summed):
            pair.gather(self.sorted, n)
            for c in range(self.total_cells):  # the cells' sources (pair.is_source: the liquid), for solid rows
                m = 0
                for s in range(self.cell_start[c], self.cell_start[c + 1]):
                    m += ti.select(pair.is_source(s), 1, 0)
                self.cell_sources[c] = m
            self._scan_into(self.cell_sources, 0, self.source_start, self.total_cells)
        for i in range(n):
            xi = x[i]
            ci, fi = self.locate(xi)
            start = self.row_start[i]
            room = self.row_start[i + 1] - start
            nk = 0
            acc = ti.Vector.zero(float, self.dim)
            summing, listed = True, True
            if ti.static(summed):
                if not pair.is_source_row(i):  # a solid row: its pair sum and list only near a source (docstring)
                    near_pair, near_kernel = False, False
                    for k in range(self.n_segments):
                        base, d2, inside = self.row_of(ci, fi, k)
                        a, b, ok = self.trim_cells(ci, fi, k, base, d2, inside, self.radius)
                        near_pair = near_pair or (ok and self.source_start[b] > self.source_start[a])
                        a, b, ok = self.trim_cells(ci, fi, k, base, d2, inside, self.kernel_radius)
                        near_kernel = near_kernel or (ok and self.source_start[b] > self.source_start[a])
                    summing = near_pair and pair.acts_on(i)
                    listed = near_kernel
            for k in range(self.n_segments if (summing or listed) else 0):
                base, d2, inside = self.row_of(ci, fi, k)
                if ti.static(summed):
                    if summing:
                        c0, c1 = self.trim(ci, fi, k, base, d2, inside, self.radius)
                        for s in range(c0, c1):
                            r_ij = self.disp_to_slot(xi, s)
                            acc += pair.pair(i, s, r_ij, r_ij.norm_sqr())  # 0 beyond its range and for i itself
                if listed:
                    c0, c1 = self.trim(ci, fi, k, base, d2, inside, self.kernel_radius)
                    for s in range(c0, c1):
                        j = self.sorted[s]
                        r2 = self.disp_to_slot(xi, s).norm_sqr()
                        if j != i:
                            if ti.static(fill):
                                if nk < room:
                                    self.nbr[start + nk] = j  # kept only if inside: nk moves on only then
                            nk += ti.select(r2 < rk2, 1, 0)
            self.nn_kernel[i] = nk
            self.room[i] = nk if listed else self.neighbour_capacity - self.slack
            ti.atomic_max(self.max_count[None], nk)
            if ti.static(fill):
                if nk > room:
                    outgrown += 1
            if ti.static(summed):
                pair.store(i, acc)
        return outgrown

    @ti.kernel
    def _count_within(self, x: ti.template(), n: ti.i32, out: ti.types.ndarray()):
        r2 = self.radius * self.radius
        for i in range(n):
            ci, fi = self.locate(x[i])
            c = 0
            for k in range(self.n_segments):
                start, end = self.segment(ci, fi, k, self.radius)
                for s in range(start, end):
                    j = self.sorted[s]
                    if j != i and self.disp(x[i], x[j]).norm_sqr() < r2:
                        c += 1
            out[i] = c

    def count_within(self, x, n: int) -> np.ndarray:
        """Number of other particles closer than ``radius`` (the cells' range), per particle, by the same
        cell walk as the pairwise force (after :meth:`build`)."""
        out = np.zeros(n, dtype=np.int32)
        self._count_within(x, n, out)
        return out

    def sort(self, x, n: int) -> None:
        """The counting sort alone: ``sorted`` lists the particles cell by cell (Simulation.sort_by_cell)."""
        self.used = self._sort(x, n, self.slack)

    def build(self, x, n: int, pair=None) -> None:
        """Cells by counting sort, then the kernel-neighbour rows in one pass, sized by the last counts
        (a second pass, sized by this step's counts, where a row outgrew its room: the first build, a
        restart, a local compression). ``pair``: a pair sum computed in the same walk (see ``_lists``)."""
        self.sort(x, n)
        if self.used <= self.entries:
            if not self._lists(x, n, True, pair is not None, pair):
                return
        else:
            self._lists(x, n, False, False, None)  # this step's counts
        self.repeats += 1
        needed = self._plan(n, self.slack)
        if needed > self.entries:
            needed = self._plan(n, 0)
        if needed > self.entries:
            raise OverflowError(
                f"neighbour list overflow: {needed} entries needed ({needed / max(n, 1):.1f} per particle, at "
                f"most {self.max_count[None]}); allowed: <= {self.entries} (neighbour_capacity="
                f"{self.neighbour_capacity} per particle; raise neighbour_capacity or check for clumping)")
        self.used = needed
        self._lists(x, n, True, pair is not None, pair)

    @staticmethod
    def estimate_capacity(dim: int, radius_over_dx: float) -> int:
        """List entries per particle: the lattice count inside radius r (a ball's volume in dx^dim) with
        10 % headroom on the mean for compression, plus the rows' slack."""
        vol = math.pi * radius_over_dx**2 if dim == 2 else 4.0 / 3.0 * math.pi * radius_over_dx**3
        return math.ceil(1.1 * vol) + max(4, math.ceil(0.05 * vol))

    def to_numpy(self, n: int) -> list[np.ndarray]:
        """The stored (kernel-radius) neighbour index lists (for tests and observers)."""
        nbr, start, nk = self.nbr.to_numpy(), self.row_start.to_numpy()[:n], self.nn_kernel.to_numpy()[:n]
        return [nbr[s : s + c] for s, c in zip(start, nk, strict=True)]
