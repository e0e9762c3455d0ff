"""The ISPH simulation: holds the models, advances them with ``step()`` and drives ``run()``.

Taichi must be initialised (``ti.init``) by the entry point before a Simulation is made.
"""

import json
import math
import sys
import time
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import taichi as ti

from . import capillary, runtime
from .neighbours import NeighbourList
from .params import SimParams
from .particles import BODY, KIND_NAMES, LIQUID, WALL, Particles
from .pressure import PressureProjection
from .timestep import TimeStep
from .viscosity import VISCOSITY_MODELS

# A step this much shorter than the state-independent limits means the state ran away (measured: a
# non-wetting plate bridge whose pressure oscillated with doubling amplitude took dt from 3.7e-7 s to
# 5e-14 s in 60 steps, then ran 2000 steps of garbage before a NaN stopped it).
DT_COLLAPSE = 1e-3
# The cell grid's size guard: a cell costs 12 bytes and three passes of the counting sort, nothing in the walk
# (runs of cells), plus one pass of the solid-row test (neighbours.py, ``_lists``); the wet collision's box of 40 R
# around two grain shells (until 2026-12-21) would have needed 1.5e4 cells of r_c/2 per particle.
MAX_CELLS_PER_PARTICLE = 8
# Above this even at reach 1 the Simulation warns: the sort's passes over the cells then cost ≈ 10 % of a step or
# more (measured 2026-12-21: at 1,900 cells per particle, the wet collision's box of 40 R, they took half of it).
SPARSE_CELLS_PER_PARTICLE = 100


class SimulationBlewUp(RuntimeError):
    """The state became non-physical; the last good checkpoint (if any) is kept on disk."""


@dataclass
class Observer:
    """Calls ``fn(sim)`` every ``every`` seconds of simulated time (and at t = 0 and at the end)."""

    every: float
    fn: Callable
    next_t: float = 0.0


@ti.data_oriented
class Simulation:
    def __init__(self, params: SimParams, x: np.ndarray, kind: np.ndarray, v: np.ndarray | None = None,
                 body: np.ndarray | None = None, p: np.ndarray | None = None, bodies=None,
                 ids: np.ndarray | None = None):
        self.params = params
        d = params.dim
        x = np.asarray(x, dtype=np.float64)
        kind = np.asarray(kind, dtype=np.int32)
        if not np.any(kind == LIQUID):
            raise ValueError("no liquid particle; allowed: at least one particle of kind LIQUID")
        capacity = params.capacity or len(x)
        runtime.compile_for(capacity)                      # the loops' serial/parallel choice for its kernels
        self.particles = Particles(d, capacity)
        self.particles.set(x, kind, v=v, body=body, p=p, ids=ids)
        self._order = None  # scratch of sort_by_cell when rigid-body particles hold their slots
        profile = capillary.get_profile(params.profile)
        self.strengths = capillary.PairStrengths.from_sigma_theta(
            profile, d, params.sigma, params.theta_deg, params.rc, params.h, params.dx, kappa=params.kappa,
            wetting=params.wetting, adhesion_ratio=params.adhesion_ratio, wall_pressure=params.wall_pressure)
        # the cells' range: the widest interaction present, r_c only with surface tension (σ = 0: 2h, the kernel's;
        # the dam break of bench/peers.py walks 100 instead of 225 candidates per particle)
        radius = max(params.rc if self.strengths.active else 0.0, 2.0 * params.h)
        k_cap = params.neighbour_capacity or NeighbourList.estimate_capacity(d, 2.0 * params.h / params.dx)
        # cells of r_c/3 in 3D and r_c/2 in 2D (fewer candidates; measured: neighbours.py), or coarser where the
        # grid would hold more than MAX_CELLS_PER_PARTICLE cells per particle (a sparse domain)
        reach = next((r for r in ((3, 2) if d == 3 else (2,)) if NeighbourList.grid_cells(
            params.domain_lo, params.domain_hi, radius, r) <= MAX_CELLS_PER_PARTICLE * capacity), 1)
        cells = NeighbourList.grid_cells(params.domain_lo, params.domain_hi, radius, reach)
        if cells > SPARSE_CELLS_PER_PARTICLE * capacity:
            warnings.warn(
                f"sparse domain: the cell grid holds {cells:.3g} cells ({cells / capacity:.0f} per particle; "
                f"<= {SPARSE_CELLS_PER_PARTICLE} keeps it cheap) even with cells of the full interaction range "
                f"{radius:.3g} m, and every step passes over each cell: shrink domain_lo/domain_hi to where the "
                f"particles can go (one outside is still found, in the edge cells)", stacklevel=2)
        self.neighbours = NeighbourList(
            d, capacity, params.domain_lo, params.domain_hi, params.periodic, radius=radius,
            kernel_radius=2.0 * params.h, neighbour_capacity=k_cap, reach=reach, deterministic=runtime.on_cpu())
        self.gravity = ti.Vector.field(d, float, ())
        self.gravity[None] = params.gravity
        self.capillary = capillary.PairwiseForce(self.particles, self.neighbours, profile, params.rc,
                                                 params.mass, self.strengths)
        self.viscosity = VISCOSITY_MODELS[params.viscosity](self.particles, self.neighbours, params)
        self.pressure = PressureProjection(self.particles, self.neighbours, params, self.strengths,
                                           walls=bool(np.any(kind == WALL)))
        self.timestep = TimeStep(self.particles, params)
        self.bodies = bodies                               # free rigid grains (rigid.RigidBodies) or None
        if bodies is not None:
            bodies.attach(self)
        self.t = 0.0
        self.steps = 0
        self.dt = 0.0
        self.wall_time = 0.0

    @property
    def n(self) -> int:
        return self.particles.n

    # -- the algorithm ----------------------------------------------------------------------------
    def step(self) -> None:
        """One projection step (physics.md §4)."""
        n = self.n
        if self.params.reorder_every and self.steps % self.params.reorder_every == 0:
            self.sort_by_cell()                            # memory locality (no change to the physics)
        dt = self.timestep.limit(n)
        pair = self.capillary if self.capillary.active else None
        self.neighbours.build(self.particles.x, n, pair)   # neighbours at x^n; pairwise force eq. 3 → a_pf
        self._predict(n, dt)                               # a = g + viscosity (eq. 2) + a_pf; u* = u^n + Δt a
        self.pressure.solve(dt, n, self.gravity)           # ρ_i; PPE with free-surface diagonal and wall rows
        self.pressure.correct(n, dt, self.gravity)         # u^{n+1} = u* − Δt ∇p/ρ
        if self.bodies is not None:
            self.bodies.advance(dt)                        # grain force → Newton–Euler + DEM → move body particles
        self._advect(n, dt)                                # x^{n+1} = x^n + Δt (u^n + u^{n+1})/2
        self.dt = dt
        self.t += dt
        self.steps += 1

    def sort_by_cell(self) -> None:
        """Store the particles in the order of their cells (the counting sort of the neighbour search), so
        that the cell walk and every pair loop read neighbours that lie close in memory. Particles keep
        their ``ids`` (``state()`` is in the order they were created in). Rigid-body particles keep their
        slots (rigid.py holds their indices). Measured (2026-12-17, 3D drop of 9.2e4 particles, 2 threads,
        all kernels per step): stored in random order 2.0–2.2 s, in lattice or cell order 0.94–1.15 s."""
        n, nb = self.n, self.neighbours
        nb.sort(self.particles.x, n)
        order = nb.sorted
        if self.bodies is not None and self.bodies.n_members:
            if self._order is None:
                self._order = ti.field(ti.i32, self.particles.capacity)
            self._order_keeping_bodies(n, self._order)
            order = self._order
        self.particles.permute(order, n, extra=(nb.nn_kernel, nb.room))

    @ti.kernel
    def _order_keeping_bodies(self, n: ti.i32, order: ti.template()):
        """order = the cell order of the non-body particles, written into their present slots in turn; body
        particles stay. One serial task (grain runs are small CPU runs)."""
        kind, cell_order = ti.static(self.particles.kind, self.neighbours.sorted)
        ti.loop_config(serialize=True)
        for _ in range(1):
            slot = 0
            for s in range(n):
                j = cell_order[s]
                if kind[j] != BODY:
                    while kind[slot] == BODY:
                        slot += 1
                    order[slot] = j
                    slot += 1
            for i in range(n):
                if kind[i] == BODY:
                    order[i] = i

    @ti.kernel
    def _predict(self, n: ti.i32, dt: float):
        """a_i = g + the viscous acceleration (``viscosity.accumulate``) + a_pf_i (the pairwise force summed in
        the neighbour walk; 0 without surface tension), then u* = u^n + Δt a for the liquid; u^n kept in v0. One
        launch for the three loops (a launch costs ≈ 0.15 ms here, as much as a small system's loop)."""
        ps = self.particles
        for i in range(n):
            ps.a[i] = self.gravity[None]
        self.viscosity.accumulate(n)
        for i in range(n):
            ps.a[i] += ps.a_pf[i]
            ps.v0[i] = ps.v[i]
            if ps.kind[i] == LIQUID:
                ps.v[i] += dt * ps.a[i]

    @ti.kernel
    def _advect(self, n: ti.i32, dt: float):
        ps = self.particles
        nb = self.neighbours
        for i in range(n):
            if ps.kind[i] == LIQUID:
                ps.x[i] += 0.5 * dt * (ps.v0[i] + ps.v[i])
                for a in ti.static(range(ps.dim)):
                    if ti.static(nb.periodic[a]):
                        ps.x[i][a] -= nb.length[a] * ti.floor((ps.x[i][a] - nb.lo[a]) / nb.length[a])

    # -- state ------------------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        return self.particles.to_numpy()

    def liquid_positions(self) -> np.ndarray:
        s = self.state()
        return s["x"][s["kind"] == LIQUID]

    def diagnostics(self) -> dict:
        return {"t": self.t, "step": self.steps, "dt": self.dt, "dt_limit": self.timestep.binding,
                "cg_iterations": self.pressure.iterations, "cg_residual": self.pressure.residual,
                "umax": self.timestep.vmax, "max_neighbours": int(self.neighbours.max_count[None])}

    def save_checkpoint(self, path) -> None:
        from .io import save_checkpoint

        s = self.particles.to_numpy(storage_order=True)  # storage order: the resumed run sums in the same order
        arrays = {k: s[k] for k in ("x", "v", "p", "kind", "body", "ids")}
        if self.bodies is not None:
            arrays.update(self.bodies.checkpoint_arrays())
        meta = {"t": self.t, "steps": self.steps, "dt": self.dt,
                "params": json.loads(json.dumps(self.params.to_dict(), default=_json_default))}
        save_checkpoint(path, arrays, meta)

    @classmethod
    def from_checkpoint(cls, path, bodies=None, **param_changes) -> "Simulation":
        """Resume from :meth:`save_checkpoint`. A checkpoint with rigid grains needs ``bodies``: a
        RigidBodies built as for the original run (its grains' state is then taken from the file)."""
        from .io import load_checkpoint

        arrays, meta = load_checkpoint(path)
        pd = meta["params"]
        pd["dt_max"] = math.inf if pd.get("dt_max") in (None, "inf") else pd["dt_max"]
        params = SimParams.from_dict(pd).replace(**param_changes)
        has_grains = "grain_x_cm" in arrays
        if has_grains and bodies is None:
            raise ValueError(f"checkpoint {path} holds {len(arrays['grain_x_cm'])} rigid grains; allowed: "
                             f"pass bodies= a RigidBodies built as for the original run (a validation case's "
                             f"run folder: run the same case line again, it resumes)")
        if bodies is not None and not has_grains:
            raise ValueError(f"checkpoint {path} holds no rigid grains; allowed: bodies=None")
        sim = cls(params, arrays["x"], arrays["kind"], v=arrays["v"], body=arrays["body"], p=arrays["p"],
                  bodies=bodies, ids=arrays.get("ids"))
        if bodies is not None:
            bodies.restore(arrays)
        sim.t, sim.steps, sim.dt = meta["t"], meta["steps"], meta["dt"]
        return sim

    def vtu_fields(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        s = self.state()
        return s["x"], {"v": s["v"], "p": s["p"], "rho": s["rho"], "kind": s["kind"].astype(np.int32)}

    # -- driver -----------------------------------------------------------------------------------
    def run(self, t_end: float, observers: Iterable[Observer] = (), *, output_dir=None,
            frame_every: float | None = None, checkpoint_every: float | None = None,
            max_steps: int | None = None, progress: bool | None = None) -> None:
        """Advance to ``t_end`` [s]. VTU frames (+ .pvd) and checkpoints go to ``output_dir``."""
        from tqdm import tqdm

        observers = list(observers)
        series = None
        out = Path(output_dir) if output_dir is not None else None
        if out is not None and frame_every:
            from .io import PvdSeries

            series = PvdSeries(out, "particles")
        next_frame = self.t
        next_ckpt = self.t + (checkpoint_every or math.inf)
        ckpt_path = out / "checkpoint.npz" if out is not None else None
        if progress is None:
            progress = sys.stderr.isatty()
        bar = tqdm(total=t_end, initial=min(self.t, t_end), unit="s", disable=not progress,
                   bar_format="{l_bar}{bar}| t={n:.3e}/{total:.3e} s [{elapsed}<{remaining}] {postfix}")
        start = time.perf_counter()
        steps0 = self.steps
        try:
            while True:
                for ob in observers:
                    if self.t >= ob.next_t - 1e-15:
                        ob.fn(self)
                        ob.next_t = self.t + ob.every
                if series is not None and self.t >= next_frame - 1e-15:
                    series.add(self.t, *self.vtu_fields())
                    next_frame = self.t + frame_every
                if self.t >= t_end or (max_steps is not None and self.steps - steps0 >= max_steps):
                    break
                try:
                    self.step()
                    self._check_health()
                except (FloatingPointError, OverflowError) as err:
                    kept = f"; last good checkpoint kept at {ckpt_path}" if ckpt_path and ckpt_path.exists() else ""
                    raise SimulationBlewUp(f"t={self.t:.6e} s step={self.steps}: {err}; "
                                           f"diagnostics={self.diagnostics()}{kept}") from err
                if ckpt_path is not None and self.t >= next_ckpt:
                    self.save_checkpoint(ckpt_path)
                    next_ckpt = self.t + checkpoint_every
                bar.update(min(self.t, t_end) - bar.n)
                if progress and self.steps % 20 == 0:
                    rate = (self.steps - steps0) / max(time.perf_counter() - start, 1e-9)
                    bar.set_postfix_str(f"{rate:.0f} steps/s, CG {self.pressure.iterations}, "
                                        f"dt by {self.timestep.binding}")
        finally:
            bar.close()
            self.wall_time += time.perf_counter() - start
        for ob in observers:
            if self.t > ob.next_t - ob.every + 1e-15:  # the last call was before the final state
                ob.fn(self)

    def _check_health(self) -> None:
        fixed = self.timestep.fixed_min
        if math.isfinite(fixed) and self.dt < DT_COLLAPSE * fixed:
            raise FloatingPointError(
                f"time step collapsed: dt = {self.dt:.3e} s (set by the {self.timestep.binding} limit; |u|max = "
                f"{self.timestep.vmax:.3e} m/s, |p|max = {self.timestep.pmax:.3e} Pa) < {DT_COLLAPSE:g} x the "
                f"viscous/capillary/gravity limit {fixed:.3e} s; rerun with dt_safety < "
                f"{self.params.dt_safety:g} or a larger density_relax (a 2D bridge 110 dx long on a 150° wall needed "
                f"0.75 at density_relax 0.05, docs/measurements.md)")
        if self.pressure.residual > 1e-2 and self.pressure.iterations >= self.params.cg_max_iter:
            raise FloatingPointError(f"pressure solve did not converge (residual {self.pressure.residual:.2e} "
                                     f"after {self.pressure.iterations} iterations)")
        if not math.isfinite(self.pressure.residual):
            raise FloatingPointError("non-finite pressure residual")


def _json_default(o):
    if isinstance(o, float) and math.isinf(o):
        return "inf"
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON-serialisable: {o!r}")


__all__ = ["Simulation", "Observer", "SimulationBlewUp", "KIND_NAMES"]
