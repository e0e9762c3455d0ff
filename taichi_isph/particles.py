"""Struct-of-arrays particle state. Liquid, fixed wall and rigid-body particles live in one set."""

import numpy as np
import taichi as ti

LIQUID, WALL, BODY = 0, 1, 2
KIND_NAMES = {LIQUID: "liquid", WALL: "wall", BODY: "body"}


def upload(field, array) -> None:
    """``field.from_numpy`` with the array cast to the field's dtype first (f32 runs: no implicit
    f64 → f32 assignment in Taichi's copy kernel, and its precision warning)."""
    from taichi.lang.util import to_numpy_type

    field.from_numpy(np.ascontiguousarray(array, dtype=to_numpy_type(field.dtype)))


@ti.data_oriented
class Particles:
    """Fields (SI units); ``n`` live particles out of a fixed ``capacity``.

    x     position [m]                  v      velocity [m/s] (walls: wall velocity)
    v0    velocity at the start of the step [m/s]
    a     non-pressure acceleration [m/s²] (viscous + pairwise + gravity)
    a_pf  pairwise-force acceleration alone [m/s²] (enters the wall-pressure extrapolation; 0 on fixed walls and on
          solids with no liquid within r_c, whose sums are skipped: neighbours.py, ``_lists``)
    a_w   acceleration of a solid particle [m/s²] (0 for fixed walls; rigid grains: set by rigid.py;
          enters the wall-pressure extrapolation)
    p     pressure [Pa]                 rho    kernel-summation density [kg/m³] (ρ0 on a solid with no liquid
                                               within 2h: its neighbour row is not built)
    kind  LIQUID / WALL / BODY          body   rigid-body id (−1 if none)
    ids   the particle's index in the arrays it was created from (``set``): the storage order changes
          when the Simulation sorts the particles by cell (``permute``); ``to_numpy`` returns that order
    """

    def __init__(self, dim: int, capacity: int):
        if capacity < 1:
            raise ValueError(f"particle capacity={capacity} not allowed; allowed: capacity >= 1")
        self.dim, self.capacity = dim, capacity
        vec = ti.types.vector(dim, float)
        self.x = ti.field(vec, capacity)
        self.v = ti.field(vec, capacity)
        self.v0 = ti.field(vec, capacity)
        self.a = ti.field(vec, capacity)
        self.a_pf = ti.field(vec, capacity)
        self.a_w = ti.field(vec, capacity)
        self.p = ti.field(float, capacity)
        self.rho = ti.field(float, capacity)
        self.kind = ti.field(ti.i32, capacity)
        self.body = ti.field(ti.i32, capacity)
        self.ids = ti.field(ti.i32, capacity)
        self.n = 0
        self._scratch = None  # (vector, float, int) fields of the permutation, allocated on first use

    # every per-particle field, the ones permute() moves
    @property
    def _vector_fields(self):
        return (self.x, self.v, self.v0, self.a, self.a_pf, self.a_w)

    @property
    def _scalar_fields(self):
        return (self.p, self.rho)

    @property
    def _int_fields(self):
        return (self.kind, self.body, self.ids)

    def set(self, x: np.ndarray, kind: np.ndarray, v: np.ndarray | None = None,
            body: np.ndarray | None = None, p: np.ndarray | None = None, ids: np.ndarray | None = None) -> None:
        """Load particles from NumPy arrays (host → device), in storage order; ``ids`` (a permutation of
        0..n−1, default the identity) is each particle's index in :meth:`to_numpy`'s order."""
        n = len(x)
        if n > self.capacity:
            raise ValueError(f"particle count {n} exceeds capacity={self.capacity}; allowed: <= capacity")
        if x.shape != (n, self.dim):
            raise ValueError(f"positions have shape {x.shape}; expected ({n}, {self.dim})")

        def pad(a, shape, dtype):
            out = np.zeros((self.capacity,) + shape, dtype=dtype)
            out[:n] = a
            return out

        self.n = n
        upload(self.x, pad(x, (self.dim,), np.float64))
        upload(self.v, pad(np.zeros_like(x) if v is None else v, (self.dim,), np.float64))
        upload(self.p, pad(np.zeros(n) if p is None else p, (), np.float64))
        upload(self.kind, pad(np.asarray(kind, dtype=np.int32), (), np.int32))
        body = np.full(n, -1, dtype=np.int32) if body is None else np.asarray(body, dtype=np.int32)
        upload(self.body, pad(body, (), np.int32))
        ids = np.arange(n, dtype=np.int32) if ids is None else np.asarray(ids, dtype=np.int32)
        if ids.shape != (n,) or not np.array_equal(np.sort(ids), np.arange(n)):
            raise ValueError(f"particle ids (shape {ids.shape}) not allowed; allowed: a permutation of 0..{n - 1}")
        upload(self.ids, pad(ids, (), np.int32))
        self.v0.fill(0)
        self.a.fill(0)
        self.a_pf.fill(0)
        self.a_w.fill(0)
        self.rho.fill(0)

    def to_numpy(self, storage_order: bool = False) -> dict[str, np.ndarray]:
        """x, v, p, rho, kind, body of the n particles, in the order of the arrays they were created from
        (``ids``), or in storage order (with ``ids``: what a checkpoint needs to resume bit-identically)."""
        n = self.n
        out = {
            "x": self.x.to_numpy()[:n].astype(np.float64),
            "v": self.v.to_numpy()[:n].astype(np.float64),
            "p": self.p.to_numpy()[:n].astype(np.float64),
            "rho": self.rho.to_numpy()[:n].astype(np.float64),
            "kind": self.kind.to_numpy()[:n],
            "body": self.body.to_numpy()[:n],
        }
        ids = self.ids.to_numpy()[:n]
        if storage_order:
            out["ids"] = ids
            return out
        if np.array_equal(ids, np.arange(n)):
            return out
        back = np.empty(n, dtype=np.int64)
        back[ids] = np.arange(n)
        return {k: a[back] for k, a in out.items()}

    # -- storage order ----------------------------------------------------------------------------
    def permute(self, order, n: int, extra=()) -> None:
        """Storage slot k gets the particle now in slot order[k] (``order``: an i32 field holding a
        permutation of 0..n−1), for every per-particle field and the i32 fields in ``extra`` (e.g. the
        neighbour rows' last counts). Memory locality: the Simulation sorts the particles by cell."""
        if self._scratch is None:
            vec = ti.types.vector(self.dim, float)
            self._scratch = (ti.field(vec, self.capacity), ti.field(float, self.capacity),
                             ti.field(ti.i32, self.capacity))
        tv, tf, tint = self._scratch
        for f in self._vector_fields:
            self._gather(f, tv, order, n)
        for f in self._scalar_fields:
            self._gather(f, tf, order, n)
        for f in self._int_fields + tuple(extra):
            self._gather(f, tint, order, n)

    @ti.kernel
    def _gather(self, f: ti.template(), tmp: ti.template(), order: ti.template(), n: ti.i32):
        for k in range(n):
            tmp[k] = f[order[k]]
        for k in range(n):
            f[k] = tmp[k]
