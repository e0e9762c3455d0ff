"""Cell-list neighbour search by counting sort, periodic in any chosen axes.

The cell edge is ≥ the interaction radius, so every neighbour lies in the 3^d surrounding cells.
Positions outside the grid box on a non-periodic axis are clamped into the edge cells: clamping is
1-Lipschitz on the cell index, so the search stays exact. Each step a per-particle neighbour list
(fixed capacity, overflow checked) is built once and reused by every pair loop, including every CG
iteration. The neighbours inside the kernel support 2h fill a row from the front (``nn_kernel``), the
pairwise-force-only ones from the back (``nn_far``).
On the CPU the scatter is serialised so that the lists, and therefore every sum, are deterministic
(bit-identical restarts).
"""

import math

import numpy as np
import taichi as ti


@ti.data_oriented
class NeighbourList:
    def __init__(self, dim: int, capacity: int, lo, hi, periodic, radius: float, kernel_radius: float,
                 max_neighbours: int, deterministic: bool, kernel_capacity: int | None = None):
        self.dim = dim
        self.radius = float(radius)
        self.kernel_radius = float(kernel_radius)
        self.deterministic = bool(deterministic)
        self.periodic = tuple(bool(p) for p in periodic)
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        length = hi - lo
        ncell = np.maximum(np.floor(length / radius).astype(int), 1)
        for a in range(dim):
            if self.periodic[a] and ncell[a] < 3:
                raise ValueError(
                    f"periodic axis {a}: domain length {length[a]:.3g} m holds {ncell[a]} cells of "
                    f"{radius:.3g} m; allowed: >= 3 cells (length >= 3 x interaction radius)")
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
        self.max_neighbours = int(max_neighbours)
        # kernel-support neighbours (stored first): their own capacity bounds the PPE coefficient table
        self.kernel_capacity = min(int(kernel_capacity or max_neighbours), self.max_neighbours)

        self.cell_count = ti.field(ti.i32, total)
        self.cell_start = ti.field(ti.i32, total + 1)
        self.cell_fill = ti.field(ti.i32, total)
        self.particle_cell = ti.field(ti.i32, capacity)
        self.sorted = ti.field(ti.i32, capacity)
        self.nbr = ti.field(ti.i32, (capacity, self.max_neighbours))
        self.nn_kernel = ti.field(ti.i32, capacity)  # entries [0, nn_kernel): r < 2h
        self.nn_far = ti.field(ti.i32, capacity)     # entries [K − nn_far, K): 2h ≤ r < radius
        self.overflow = ti.field(ti.i32, ())
        self.max_count = ti.field(ti.i32, ())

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

    @ti.kernel
    def _lists(self, x: ti.template(), n: ti.i32):
        """One pass over the 3^d cells: kernel neighbours fill a row from the front, the
        pairwise-only ones (2h ≤ r < r_c) from the back."""
        rk2 = self.kernel_radius * self.kernel_radius
        rr2 = self.radius * self.radius
        K = self.max_neighbours
        for i in range(n):
            ci = self.cell_of(x[i])
            nk, nf = 0, 0
            for off in ti.static(ti.grouped(ti.ndrange(*([(-1, 2)] * self.dim)))):
                cj = ci + off
                inside = True
                for a in ti.static(range(self.dim)):
                    if ti.static(self.periodic[a]):
                        cj[a] = (cj[a] + self.ncell[a]) % self.ncell[a]
                    elif cj[a] < 0 or cj[a] >= self.ncell[a]:
                        inside = False
                if inside:
                    c = self.linear(cj)
                    for s in range(self.cell_start[c], self.cell_start[c + 1]):
                        j = self.sorted[s]
                        if j != i:
                            r2 = self.disp(x[i], x[j]).norm_sqr()
                            if r2 < rk2:
                                if nk < self.kernel_capacity and nk + nf < K:
                                    self.nbr[i, nk] = j
                                nk += 1
                            elif r2 < rr2:
                                if nk + nf < K:
                                    self.nbr[i, K - 1 - nf] = j
                                nf += 1
            self.nn_kernel[i] = ti.min(nk, self.kernel_capacity)
            self.nn_far[i] = nf
            ti.atomic_max(self.max_count[None], nk + nf)
            if nk > self.kernel_capacity or nk + nf > K:
                self.overflow[None] = 1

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
        """Neighbour index lists, kernel neighbours first (for tests and observers)."""
        nbr, nk, nf = self.nbr.to_numpy()[:n], self.nn_kernel.to_numpy()[:n], self.nn_far.to_numpy()[:n]
        K = self.max_neighbours
        return [np.concatenate([nbr[i, : nk[i]], nbr[i, K - nf[i]:][::-1]]) for i in range(n)]
