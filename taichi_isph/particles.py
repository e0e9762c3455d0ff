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
    a_pf  pairwise-force acceleration alone [m/s²] (enters the wall-pressure extrapolation)
    a_w   acceleration of a solid particle [m/s²] (0 for fixed walls; rigid grains: set by rigid.py;
          enters the wall-pressure extrapolation)
    p     pressure [Pa]                 rho    kernel-summation density [kg/m³]
    kind  LIQUID / WALL / BODY          body   rigid-body id (−1 if none)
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
        self.n = 0

    def set(self, x: np.ndarray, kind: np.ndarray, v: np.ndarray | None = None,
            body: np.ndarray | None = None, p: np.ndarray | None = None) -> None:
        """Load particles from NumPy arrays (host → device)."""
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
        self.v0.fill(0)
        self.a.fill(0)
        self.a_pf.fill(0)
        self.a_w.fill(0)
        self.rho.fill(0)

    def to_numpy(self) -> dict[str, np.ndarray]:
        n = self.n
        return {
            "x": self.x.to_numpy()[:n].astype(np.float64),
            "v": self.v.to_numpy()[:n].astype(np.float64),
            "p": self.p.to_numpy()[:n].astype(np.float64),
            "rho": self.rho.to_numpy()[:n].astype(np.float64),
            "kind": self.kind.to_numpy()[:n],
            "body": self.body.to_numpy()[:n],
        }
