"""Cell-list neighbour search by counting sort, periodic in any chosen axes.

The cell edge is ≥ radius/reach, with radius the largest interaction range (r_c of the pairwise
force), so every neighbour lies in the (2 reach + 1)^d surrounding cells; reach = 2 scans 42 % fewer
candidates than reach = 1 in 3D (125 cells of (r_c/2)³ against 27 of r_c³). Measured (2 threads,
2026-12-14): the 3D step at 1e5 particles is 16 % faster with reach 2, the 2D step 12 % slower (the
candidates fall only from 324 to 225 there, for 25 cells instead of 9), so the Simulation uses 2 in 3D
and 1 in 2D, and 1 in a sparse 3D domain too (more than 2 cells of r_c/2 per particle, e.g. the wet
collision's box around two grain shells: 3.0e8 such cells for 2e4 particles). Positions outside
the grid box on a non-periodic axis are clamped into the edge cells: clamping is 1-Lipschitz on the
cell index, so the search stays exact.
Each step a per-particle list of the neighbours inside the kernel support 2h (fixed capacity,
overflow checked) is built once and reused by every kernel-weighted pair loop, including every CG
iteration. The pairwise force, whose range r_c is wider (3.4× as many partners in 3D) but which is
summed once per step, walks the cells instead (:meth:`NeighbourList.cell_range`): storing its
partners cost 5.9 KB per particle in 3D, 60 % of the engine's memory.
On the CPU the scatter is serialised so that the lists, and therefore every sum, are deterministic
(bit-identical restarts).
"""

import math

import numpy as np
import taichi as ti


@ti.data_oriented
class NeighbourList:
    def __init__(self, dim: int, capacity: int, lo, hi, periodic, radius: float, kernel_radius: float,
                 max_neighbours: int, deterministic: bool, reach: int = 2):
        """``radius``: the widest pair range walked through the cells; ``kernel_radius``: the range of the
        stored lists, ≤ radius; ``max_neighbours``: their capacity per particle; ``reach``: cells per radius."""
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
        self.n_around = (2 * self.reach + 1) ** dim  # cells walked around each particle's own
        ncell = self.grid_shape(lo, hi, radius, reach)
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
        self.max_neighbours = int(max_neighbours)

        self.cell_count = ti.field(ti.i32, total)
        self.cell_start = ti.field(ti.i32, total + 1)
        self.cell_fill = ti.field(ti.i32, total)
        self.particle_cell = ti.field(ti.i32, capacity)
        self.sorted = ti.field(ti.i32, capacity)
        self.nbr = ti.field(ti.i32, (capacity, self.max_neighbours))
        self.nn_kernel = ti.field(ti.i32, capacity)  # entries [0, nn_kernel) of row i: r < kernel_radius
        self.overflow = ti.field(ti.i32, ())
        self.max_count = ti.field(ti.i32, ())

    @staticmethod
    def grid_shape(lo, hi, radius: float, reach: int) -> np.ndarray:
        """Cells per axis, each of edge ≥ radius/reach, in the box [lo, hi]."""
        length = np.asarray(hi, float) - np.asarray(lo, float)
        return np.maximum(np.floor(length / (radius / reach)).astype(int), 1)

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
    def cell_of(self, x):
        c = ti.Vector.zero(ti.i32, self.dim)
        for a in ti.static(range(self.dim)):
            s = (x[a] - self.lo[a]) / self.cell[a]
            if ti.static(self.periodic[a]):
                s -= ti.floor(s / self.ncell[a]) * self.ncell[a]
            c[a] = ti.min(ti.max(ti.cast(ti.floor(s), ti.i32), 0), self.ncell[a] - 1)
        return c

    @ti.func
    def linear(self, c):
        k = 0
        for a in ti.static(range(self.dim)):
            k += c[a] * self.stride[a]
        return k

    # -- build ------------------------------------------------------------------------------------
    @ti.kernel
    def _count(self, x: ti.template(), n: ti.i32):
        for c in range(self.total_cells):
            self.cell_count[c] = 0
        for i in range(n):
            c = self.linear(self.cell_of(x[i]))
            self.particle_cell[i] = c
            ti.atomic_add(self.cell_count[c], 1)

    @ti.kernel
    def _scan(self):
        ti.loop_config(serialize=True)
        for c in range(self.total_cells):
            if c == 0:
                self.cell_start[0] = 0
            self.cell_start[c + 1] = self.cell_start[c] + self.cell_count[c]
        for c in range(self.total_cells):
            self.cell_fill[c] = self.cell_start[c]

    @ti.kernel
    def _scatter_serial(self, n: ti.i32):
        ti.loop_config(serialize=True)
        for i in range(n):
            c = self.particle_cell[i]
            self.sorted[self.cell_fill[c]] = i
            self.cell_fill[c] += 1

    @ti.kernel
    def _scatter_parallel(self, n: ti.i32):
        for i in range(n):
            c = self.particle_cell[i]
            slot = ti.atomic_add(self.cell_fill[c], 1)
            self.sorted[slot] = i

    @ti.func
    def cell_range(self, ci, k):
        """[start, end) in ``sorted`` of the k-th cell around cell ``ci``, k in range(self.n_around)
        (wrapped on periodic axes; empty beyond an open edge). A runtime loop, not unrolled: 125 copies
        of a pair loop (reach 2 in 3D) take LLVM minutes to compile."""
        w = 2 * self.reach + 1
        cj = ci
        inside = True
        q = k
        for a in ti.static(range(self.dim)):
            cj[a] += q % w - self.reach
            q //= w
            if ti.static(self.periodic[a]):
                cj[a] = (cj[a] + self.ncell[a]) % self.ncell[a]
            elif cj[a] < 0 or cj[a] >= self.ncell[a]:
                inside = False
        start, end = 0, 0
        if inside:
            c = self.linear(cj)
            start, end = self.cell_start[c], self.cell_start[c + 1]
        return start, end

    @ti.kernel
    def _lists(self, x: ti.template(), n: ti.i32):
        """One pass over the neighbouring cells: the neighbours inside the kernel radius."""
        rk2 = self.kernel_radius * self.kernel_radius
        for i in range(n):
            ci = self.cell_of(x[i])
            nk = 0
            for k in range(self.n_around):
                start, end = self.cell_range(ci, k)
                for s in range(start, end):
                    j = self.sorted[s]
                    if j != i and self.disp(x[i], x[j]).norm_sqr() < rk2:
                        if nk < self.max_neighbours:
                            self.nbr[i, nk] = j
                        nk += 1
            self.nn_kernel[i] = ti.min(nk, self.max_neighbours)
            ti.atomic_max(self.max_count[None], nk)
            if nk > self.max_neighbours:
                self.overflow[None] = 1

    @ti.kernel
    def _count_within(self, x: ti.template(), n: ti.i32, out: ti.types.ndarray()):
        r2 = self.radius * self.radius
        for i in range(n):
            ci = self.cell_of(x[i])
            c = 0
            for k in range(self.n_around):
                start, end = self.cell_range(ci, k)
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

    def build(self, x, n: int) -> None:
        self.overflow[None] = 0
        self.max_count[None] = 0
        self._count(x, n)
        self._scan()
        if self.deterministic:
            self._scatter_serial(n)
        else:
            self._scatter_parallel(n)
        self._lists(x, n)
        if self.overflow[None]:
            raise OverflowError(
                f"neighbour list overflow: a particle has {self.max_count[None]} neighbours; allowed: "
                f"<= max_neighbours={self.max_neighbours} (raise max_neighbours or check for clumping)")

    @staticmethod
    def estimate_capacity(dim: int, radius_over_dx: float) -> int:
        """Neighbours of a lattice particle inside radius r, with 60 % headroom for compression."""
        vol = math.pi * radius_over_dx**2 if dim == 2 else 4.0 / 3.0 * math.pi * radius_over_dx**3
        return int(1.6 * vol) + 16

    def to_numpy(self, n: int) -> list[np.ndarray]:
        """The stored (kernel-radius) neighbour index lists (for tests and observers)."""
        nbr, nk = self.nbr.to_numpy()[:n], self.nn_kernel.to_numpy()[:n]
        return [nbr[i, : nk[i]] for i in range(n)]
