"""Side-by-side throughput against peer SPH codes on the same machine (``make bench-peers``).

Cases (issue #5), each run by our engine (ISPH + pairwise force) and by SPlisHSPlasH (``pysplishsplash``,
DFSPH; Becker & Teschner 2007 cohesion on the surface-tension cases), with the same particle spacing,
the same particle count (lattice blocks of equal side), the same fixed time step and 2 threads each:

* ``drop2d``   2D square drop relaxing, no gravity, ≈ 1.6 k, 6.4 k, 25.6 k, 100 k particles
* ``drop3d``   3D cube relaxing towards a sphere, no gravity, ≈ 1e4, 1e5 particles
* ``dambreak`` 2D dam break without surface tension (+ PySPH SISPH / IISPH where PySPH is installed)

Compile and set-up are excluded: each code runs ``--warmup`` untimed steps first, then the timed steps.
SPlisHSPlasH runs in a subprocess of this script (its wheel needs ``LD_PRELOAD=libGLdispatch.so.0`` here,
see shared/design/peer-baselines.md), headless, from a scene file this script writes.

    python bench/peers.py [--quick] [--budget 900] [--cases drop2d drop3d dambreak] [--json bench/peers.json]

See bench/README.md ("Peers").
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from engine import _loadavg, cpu_model, git_hash  # noqa: E402

from taichi_isph.io import atomic_write_json  # noqa: E402

RHO = 1000.0
G = 9.81
# our engine's native drop regime: calibration.drop_params at dx = 1e-5 m, σ = 0.072 N/m, μ = 0.02 Pa s, with
# Δt at its capillary limit 0.25 √(ρ dx³/(2πσ)). The peers' scenes use dx = 1e-2 (2D) / 4e-2 m (3D) and Δt =
# 1e-4 / 1e-3 s; we run the *same dimensionless problem* at those dx and Δt: σ is set so that the capillary limit
# is Δt / 0.9 (so the fixed Δt binds), μ so that the Ohnesorge number μ/√(ρσR) equals the native one.
NATIVE = {"dx": 1.0e-5, "sigma": 0.072, "mu": 0.02}

CASES = {
    # side lengths in particles: N = side^dim
    "drop2d": {"dim": 2, "dx": 0.01, "dt": 1.0e-4, "sides": [40, 80, 160, 316], "quick_sides": [40]},
    "drop3d": {"dim": 3, "dx": 0.04, "dt": 1.0e-3, "sides": [22, 47], "quick_sides": [22]},
    # column a × 2a (a = 1 m, 40 × 80 particles) in a tank 4a × 4a (PySPH's dam_break_2d geometry at --dx 0.025);
    # T* = t √(2g/a) (Martin & Moyce 1952)
    "dambreak": {"dim": 2, "dx": 0.025, "dt": 5.0e-4, "sides": [40], "quick_sides": [40], "t_star": 2.0},
}

# Martin & Moyce (1952), Phil. Trans. R. Soc. A 244, 312, column with n² = 2 (height 2a): surge front
# Z = z/a against T = t √(2g/a) — the digitisation used by Koshizuka & Oka (1996) and most SPH papers
MARTIN_MOYCE = np.array([
    (0.00, 1.00), (0.41, 1.11), (0.84, 1.22), (1.19, 1.44), (1.43, 1.67), (1.63, 1.89), (1.83, 2.11),
    (1.98, 2.33), (2.20, 2.56), (2.32, 2.78), (2.51, 3.00), (2.65, 3.22), (2.83, 3.44), (2.98, 3.67),
    (3.11, 3.89), (3.33, 4.11)])


def scaled_material(dx: float, dt: float) -> tuple[float, float]:
    """(σ, μ) of the native drop regime at spacing ``dx`` and fixed step ``dt`` (see NATIVE)."""
    sigma = 0.81 * RHO * dx**3 / (2.0 * math.pi * (4.0 * dt) ** 2)  # capillary limit = dt / 0.9
    mu = NATIVE["mu"] * math.sqrt(sigma * dx / (NATIVE["sigma"] * NATIVE["dx"]))
    return sigma, mu


def roundness(x: np.ndarray) -> float:
    """min/max of the support function max_i (x_i − c)·u over 8 (2D) or 26 (3D) directions u (axes and
    diagonals): 1 for a disc/sphere, 1/√2 = 0.707 for a square, 1/√3 = 0.577 for a cube."""
    d = x.shape[1]
    grid = np.stack(np.meshgrid(*([[-1, 0, 1]] * d), indexing="ij"), axis=-1).reshape(-1, d)
    u = grid[np.any(grid != 0, axis=1)].astype(float)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    support = ((x - x.mean(axis=0)) @ u.T).max(axis=0)
    return float(support.min() / support.max())


def martin_moyce(t_star: float) -> float:
    return float(np.interp(t_star, MARTIN_MOYCE[:, 0], MARTIN_MOYCE[:, 1]))


# --------------------------------------------------------------------------------------------------
# ours
# --------------------------------------------------------------------------------------------------
def ours(case: str, side: int, steps: int, warmup: int, threads: int) -> dict:
    import taichi as ti

    from taichi_isph import geometry, runtime, scenarios
    from taichi_isph.params import SimParams
    from taichi_isph.particles import LIQUID, WALL
    from taichi_isph.simulation import Simulation

    cfg = CASES[case]
    dim, dx, dt = cfg["dim"], cfg["dx"], cfg["dt"]
    runtime.init("cpu", "f64", threads=threads)
    t0 = time.perf_counter()
    extra = {}
    if case in ("drop2d", "drop3d"):
        sigma, mu = scaled_material(dx, dt)
        sim = scenarios.free_drop(dim=dim, radius_dx=side / 2.0, shape="square", dx=dx, sigma=sigma, mu=mu,
                                  dt_max=dt)
        extra.update(sigma=sigma, mu=mu)
    else:
        a = side * dx
        W, H = 4 * a, 4 * a
        base = dict(dim=2, dx=dx, sigma=0.0, mu=1e-3, gravity=(0.0, -G), dt_max=dt)
        layers = scenarios.wall_layers(SimParams(**base))
        pad = (layers + 1) * dx
        params = SimParams(**base, domain_lo=(-pad, -pad), domain_hi=(W + pad, H + pad), periodic=(False, False))
        liquid = geometry.lattice_box((0.0, 0.0), (a, 2 * a), dx)
        walls = geometry.box_walls((0.0, 0.0), (W, H), dx, layers, sides=("-x", "+x", "-y"))
        x = np.vstack([liquid, walls])
        kind = np.r_[np.full(len(liquid), LIQUID), np.full(len(walls), WALL)].astype(np.int32)
        sim = Simulation(params, x, kind)
        extra.update(walls=len(walls), mu=1e-3)
    kind = sim.particles.kind.to_numpy()[: sim.n]
    n_liquid = int(np.sum(kind == LIQUID))
    dts = []
    for _ in range(warmup):
        sim.step()
        dts.append(sim.dt)
    ti.sync()
    setup = time.perf_counter() - t0
    iters = []
    start = time.perf_counter()
    for _ in range(steps):
        sim.step()
        iters.append(sim.pressure.iterations)
        dts.append(sim.dt)
    ti.sync()
    wall = time.perf_counter() - start
    st = sim.state()
    xl = st["x"][st["kind"] == LIQUID]
    sim.neighbours.build(sim.particles.x, sim.n)  # the cells at the current positions
    kind = sim.particles.kind.to_numpy()[: sim.n]  # storage order, as the lists (the steps sort it by cell)
    nnk = sim.neighbours.nn_kernel.to_numpy()[: sim.n][kind == LIQUID]
    nn = sim.neighbours.count_within(sim.particles.x, sim.n)[kind == LIQUID]  # r < r_c (pairwise force)
    res = {"particles": n_liquid, "total_particles": sim.n, "steps": steps, "wall_s": wall, "setup_s": setup,
           "steps_per_s": n_liquid * steps / wall, "iterations": float(np.mean(iters)),
           "iterations_max": int(max(iters)), "dt_min": float(min(dts)), "dt_max": float(max(dts)),
           "t_end": sim.t, "neighbours_kernel": float(nnk.mean()), "neighbours_rc": float(nn.mean()),
           "x0_min": float(xl[:, 0].min()), "positions": xl, **extra}
    del sim
    ti.reset()
    return res


# --------------------------------------------------------------------------------------------------
# SPlisHSPlasH (in a subprocess: python bench/peers.py --splash-worker SCENE STEPS WARMUP)
# --------------------------------------------------------------------------------------------------
def splash_scene(case: str, side: int, total_steps: int, becker: float) -> dict:
    cfg = CASES[case]
    dim, dx, dt = cfg["dim"], cfg["dx"], cfg["dt"]
    # a FluidBlock [lo, hi] holds the lattice points lo + k dx, k = 1 .. up to hi − dx (checked on the positions):
    # extent (side + 1) dx gives side points per axis
    conf = {"particleRadius": dx / 2.0, "simulationMethod": 4, "timeStepSize": dt, "cflMethod": 0,
            "cflMaxTimeStepSize": dt, "stopAt": (total_steps + 0.5) * dt, "enableVTKExport": False,
            "enablePartioExport": False, "boundaryHandlingMethod": 2,
            "DFSPH": {"minIterations": 2, "maxIterations": 100, "maxError": 0.1, "maxIterationsV": 100,
                      "maxErrorV": 0.1, "enableDivergenceSolver": True}}
    if dim == 2:
        conf["sim2D"] = True
    zlo, zhi = (-1.0, 1.0) if dim == 2 else (None, None)
    material = {"id": "Fluid", "density0": RHO, "viscosityMethod": 1}
    scene = {"Configuration": conf, "Materials": [material]}
    if case in ("drop2d", "drop3d"):
        conf["gravitation"] = [0.0, 0.0, 0.0]
        sigma, mu = scaled_material(dx, dt)
        material.update({"surfaceTensionMethod": 1, "Becker & Teschner 2007": {"surfaceTension": becker},
                         "Standard viscosity": {"viscosity": mu / RHO}})
        half = (side + 1) * dx / 2.0
        lo = [-half] * dim + ([zlo] if dim == 2 else [])
        hi = [half] * dim + ([zhi] if dim == 2 else [])
        scene["FluidBlocks"] = [{"denseMode": 0, "start": lo, "end": hi}]
    else:
        a = side * dx
        W, H = 4 * a, 4 * a
        conf["gravitation"] = [0.0, -G, 0.0]
        material.update({"Standard viscosity": {"viscosity": 1e-6}})
        box = sorted(Path(sys.prefix, "bin", "data", "models").glob("UnitBox.obj"))
        scene["RigidBodies"] = [{
            "geometryFile": str(box[0]) if box else "../models/UnitBox.obj", "translation": [W / 2, H / 2, 0.0],
            "rotationAxis": [1, 0, 0], "rotationAngle": 0, "scale": [W, H, 1.0], "isDynamic": False,
            "isWall": True, "mapInvert": True, "mapThickness": 0.0}]
        # Akinci et al. 2012 boundary particles sampled on the box surface (method 0): the shipped 2D dam break's
        # volume maps (method 2) cost ~250 ms/step here (SPlisHSPlasH 2.19 wheel, 2D), the particles 0.4 ms.
        # Our wall particles sit 0.5 dx outside the wall line and our liquid 0.5 dx inside (gap dx); theirs sit
        # on the surface, so their liquid starts at dx: points lo + dx .. hi − dx = dx .. a (40 × 80 as ours)
        conf["boundaryHandlingMethod"] = 0
        scene["FluidBlocks"] = [{"denseMode": 0, "start": [0.0, 0.0, zlo], "end": [a + dx, 2 * a + dx, zhi]}]
    return scene


def splash_worker(scene_path: str, steps: int, warmup: int) -> int:
    import pysplishsplash as sph

    base = sph.Exec.SimulatorBase()
    out = tempfile.mkdtemp(prefix="splash-out-")
    stop = json.loads(Path(scene_path).read_text())["Configuration"]["stopAt"]
    base.init(useGui=False, sceneFile=scene_path, stopAt=stop, outputDir=out, useCache=False)
    state: dict = {"t": [], "it": [], "itv": [], "dt": []}

    def cb():
        sim = sph.Simulation.getCurrent()
        ts = sim.getTimeStep()
        state["t"].append(time.perf_counter())
        state["it"].append(ts.getValueInt(type(ts).SOLVER_ITERATIONS))
        state["itv"].append(ts.getValueInt(type(ts).SOLVER_ITERATIONS_V))
        state["dt"].append(sph.TimeManager.getCurrent().getTimeStepSize())
        if len(state["t"]) == 1:
            fm = sim.getFluidModel(0)
            state["n"] = fm.numActiveParticles()
            state["x0"] = min(float(fm.getPosition(i)[0]) for i in range(state["n"]))
            state["t_first"] = time.perf_counter()
        if len(state["t"]) == warmup + steps:
            fm = sim.getFluidModel(0)
            n = fm.numActiveParticles()
            state["x"] = np.array([np.asarray(fm.getPosition(i), dtype=float) for i in range(n)])
            state["t_end"] = sph.TimeManager.getCurrent().getTime()

    base.setTimeStepCB(cb)
    t0 = time.perf_counter()
    base.run()
    shutil.rmtree(out, ignore_errors=True)
    t = state["t"]
    if len(t) < warmup + steps:
        print(json.dumps({"error": f"only {len(t)} steps ran"}))
        return 1
    # callback k fires after step k: the timed interval runs from the end of the warm-up to the end of the
    # last timed step
    wall = t[warmup + steps - 1] - t[warmup - 1]
    res = {"particles": int(state["n"]), "steps": steps, "wall_s": wall, "setup_s": t[warmup - 1] - t0,
           "steps_per_s": state["n"] * steps / wall,
           "iterations": float(np.mean(state["it"][warmup:warmup + steps])),
           "iterations_divergence": float(np.mean(state["itv"][warmup:warmup + steps])),
           "dt_min": float(min(state["dt"])), "dt_max": float(max(state["dt"])), "t_end": state["t_end"],
           "x0_min": float(state["x0"]), "positions": state["x"].tolist()}
    print("@@RESULT@@" + json.dumps(res))
    return 0


def peer_env(threads: int) -> dict:
    """OMP_NUM_THREADS = threads and OMP_WAIT_POLICY = passive: with the default (active) policy the peers'
    OpenMP threads spin at every barrier, and on this 2-core machine shared with other processes a SPlisHSPlasH
    step of the 2D dam break took ~210 ms instead of ~2.7 ms (measured). Set PEERS_OMP_WAIT_POLICY to override."""
    env = dict(os.environ, OMP_NUM_THREADS=str(threads),
               OMP_WAIT_POLICY=os.environ.get("PEERS_OMP_WAIT_POLICY", "passive"))
    return env


def splash_env(threads: int) -> dict:
    env = peer_env(threads)
    pre = env.get("LD_PRELOAD", "")
    if "libGLdispatch" not in pre:
        env["LD_PRELOAD"] = (pre + " " if pre else "") + "libGLdispatch.so.0"
    return env


def splash_available(threads: int) -> str | None:
    """None if pysplishsplash imports, else why not."""
    r = subprocess.run([sys.executable, "-c", "import pysplishsplash"], env=splash_env(threads),
                       capture_output=True, text=True, timeout=120, check=False)
    if r.returncode != 0:
        return f"pysplishsplash does not import: {(r.stderr or r.stdout).strip().splitlines()[-1:]}"
    return None


def splash(case: str, side: int, steps: int, warmup: int, threads: int, becker: float, timeout: float) -> dict:
    scene = splash_scene(case, side, warmup + steps, becker)
    with tempfile.TemporaryDirectory(prefix="peers-") as tmp:
        path = Path(tmp) / f"{case}_{side}.json"
        path.write_text(json.dumps(scene, indent=1))
        r = subprocess.run([sys.executable, __file__, "--splash-worker", str(path), str(steps), str(warmup)],
                           env=splash_env(threads), capture_output=True, text=True, timeout=timeout, check=False)
    res = _result(r, "SPlisHSPlasH")
    res["positions"] = res["positions"][:, : CASES[case]["dim"]]
    res["becker_coefficient"] = becker if case != "dambreak" else None
    return res


# --------------------------------------------------------------------------------------------------
# PySPH (dam break only): its shipped examples/dam_break_2d (column 1 × 2 m in a 4 × 4 m tank) at our dx, Δt and
# T*, in a subprocess: python bench/peers.py --pysph-worker SCHEME DX DT TF
# --------------------------------------------------------------------------------------------------
def pysph_available() -> str | None:
    r = subprocess.run([sys.executable, "-c", "import pysph.examples.dam_break_2d"], capture_output=True,
                       text=True, timeout=120, check=False)
    if r.returncode != 0:
        last = (r.stderr or r.stdout).strip().splitlines()[-1:] or ["?"]
        return (f"PySPH not importable ({last[0]}); it builds from source (~3 min): `make bench-pysph` "
                f"(pip install --no-build-isolation --no-binary pysph pysph==1.0b2)")
    return None


def pysph_worker(scheme: str, dx: float, dt: float, tf: float) -> int:
    import pysph.examples.dam_break_2d as example

    # the example gives its particles the module's h and m, set for its default dx = 0.03 even under --dx (PySPH
    # 1.0b2): at our dx they started 1.44× too dense and IISPH diverged in its first step. Set them for dx.
    example.h = example.hdx * dx
    example.m = dx**2 * example.ro
    out = tempfile.mkdtemp(prefix=f"pysph-{scheme}-")
    app = example.DamBreak2D()
    t0 = time.perf_counter()
    # setup() generates and compiles (Cython, cached in ~/.pysph) the step: excluded from the timing
    app.setup(["--scheme", scheme, "--openmp", "--dx", str(dx), "--timestep", str(dt), "--no-adaptive-timestep",
               "--tf", str(tf), "--disable-output", "-q", "--pfreq", str(10**9), "-d", out])
    setup = time.perf_counter() - t0
    fluid = next(pa for pa in app.particles if pa.name == "fluid")
    x0 = float(np.min(fluid.x))
    start = time.perf_counter()
    try:
        app.solver.solve(False)
    except RuntimeError as err:  # e.g. "LinkedListNNPS requires too many cells" once particles fly off
        print(f"diverged after {app.solver.count} steps at t = {app.solver.t:.3e} s ({err})", file=sys.stderr)
        return 1
    wall = time.perf_counter() - start
    steps = int(app.solver.count)
    if not np.all(np.isfinite(fluid.x)) or np.max(np.abs(fluid.x)) > 10.0:  # the tank is 4 m wide
        print(f"diverged: fluid particles at |x| up to {np.max(np.abs(fluid.x)):.3g} m", file=sys.stderr)
        return 1
    n = int(fluid.get_number_of_particles())
    solids = sum(pa.get_number_of_particles() for pa in app.particles if pa.name != "fluid")
    shutil.rmtree(out, ignore_errors=True)
    res = {"particles": n, "solid_particles": int(solids), "steps": steps, "wall_s": wall, "setup_s": setup,
           "steps_per_s": n * steps / wall, "dt": float(app.solver.dt), "t_end": float(app.solver.t),
           "x0_min": x0, "positions": np.c_[fluid.x, fluid.y].tolist(),
           "note": "first step included in the timing (PySPH compiles in setup, excluded)"}
    print("@@RESULT@@" + json.dumps(res))
    return 0


def pysph(scheme: str, dx: float, dt: float, tf: float, threads: int, timeout: float) -> dict:
    r = subprocess.run([sys.executable, __file__, "--pysph-worker", scheme, str(dx), str(dt), str(tf)],
                       env=peer_env(threads), capture_output=True, text=True, timeout=timeout, check=False)
    return _result(r, f"PySPH {scheme}")


def _result(r: subprocess.CompletedProcess, who: str) -> dict:
    for line in r.stdout.splitlines():
        if line.startswith("@@RESULT@@"):
            res = json.loads(line[len("@@RESULT@@"):])
            res["positions"] = np.asarray(res["positions"])
            return res
    tail = (r.stderr.strip().splitlines() or r.stdout.strip().splitlines() or ["no output"])[-1]
    raise RuntimeError(f"{who} worker failed (rc {r.returncode}): {tail}")


# --------------------------------------------------------------------------------------------------
# driver
# --------------------------------------------------------------------------------------------------
def accuracy(case: str, x: np.ndarray, t_end: float, side: int, x0_min: float = 0.5) -> dict:
    """Drops: roundness. Dam break: the front Z = (x_front − x0_min)/a + 1 (x0_min: the initial minimum x of the
    liquid, so that each code's column edge and wall offset cancel: the column's initial Z is 1)."""
    cfg = CASES[case]
    if case == "dambreak":
        a = side * cfg["dx"]
        t_star = t_end * math.sqrt(2 * G / a)
        from scipy.spatial import cKDTree

        # the front: the largest x of a particle still attached to the liquid (≥ 3 others within 1.5 dx);
        # the plain maximum (also reported) follows single droplets thrown ahead of the surge
        counts = np.array([len(c) - 1 for c in cKDTree(x).query_ball_point(x, 1.5 * cfg["dx"])])
        attached = x[counts >= 3, 0]
        xf = attached.max() if len(attached) else x[:, 0].max()
        z = (xf - x0_min + cfg["dx"]) / a
        ref = martin_moyce(t_star)
        return {"metric": "front Z = x_front/a", "t_star": t_star, "value": float(z), "martin_moyce": ref,
                "rel_error": float(z / ref - 1.0), "value_max_x": float((x[:, 0].max() - x0_min + cfg["dx"]) / a),
                "detached": int(np.sum(counts < 3))}
    start = 1 / math.sqrt(2) if cfg["dim"] == 2 else 1 / math.sqrt(3)
    sigma, _ = scaled_material(cfg["dx"], cfg["dt"])
    R = side * cfg["dx"] / 2.0
    tcap = math.sqrt(RHO * R**3 / sigma)
    return {"metric": "roundness (1 = disc/sphere)", "value": roundness(x), "initial": start,
            "t_over_tcap": t_end / tcap}


def steps_for(case: str, n: int, quick: bool) -> int:
    if quick:
        return 10 if case != "dambreak" else 20
    cfg = CASES[case]
    if case == "dambreak":
        a = cfg["sides"][0] * cfg["dx"]
        return int(round(cfg["t_star"] / math.sqrt(2 * G / a) / cfg["dt"]))
    work = 3.0e6 if cfg["dim"] == 2 else 1.0e6  # particle-steps of ours per size (~20–40 s at our rates)
    return max(10, min(2000, int(work / n)))


def fmt(v, spec: str) -> str:
    return "–" if v is None else format(v, spec)


def accuracy_text(case: str, acc: dict | None) -> str:
    o, p = (acc or {}).get("ours") or {}, (acc or {}).get("peer") or {}
    if case == "dambreak":
        ref = o.get("martin_moyce") or p.get("martin_moyce")
        return (f"Z(T*={fmt(o.get('t_star') or p.get('t_star'), '.2f')}) {fmt(o.get('value'), '.2f')} | "
                f"{fmt(p.get('value'), '.2f')}; M&M {fmt(ref, '.2f')}")
    start = o.get("initial") or p.get("initial")
    return (f"round {fmt(o.get('value'), '.3f')} | {fmt(p.get('value'), '.3f')} (start {fmt(start, '.3f')}, "
            f"t/t_cap {fmt(o.get('t_over_tcap'), '.2f')})")


def print_table(rows: list[dict], header: bool = True) -> None:
    if header:
        print(f"{'case':<9} {'N':>7} {'peer':<24} {'ours p-s/s':>10} {'peer p-s/s':>10} {'ratio':>6} {'it ours':>7} "
              f"{'it peer':>7} {'nn':>5}  accuracy: ours | peer")
    for r in rows:
        head = f"{r['case']:<9} {fmt(r.get('particles'), '>7,d')} {r['peer']:<24}"
        if r.get("skipped"):
            print(f"{head} skipped: {r['skipped']}", flush=True)
            continue
        print(f"{head} {fmt(r['ours_steps_per_s'], '>10.3e')} {fmt(r['peer_steps_per_s'], '>10.3e')} "
              f"{fmt(r['ratio'], '>6.3f')} {fmt(r['ours_iterations'], '>7.1f')} {fmt(r['peer_iterations'], '>7.1f')} "
              f"{fmt(r.get('ours_neighbours_kernel'), '>5.0f')}  {accuracy_text(r['case'], r.get('accuracy'))}",
              flush=True)


def strip(res: dict | None) -> dict | None:
    return None if res is None else {k: v for k, v in res.items() if k != "positions"}


def empty_row(case: str, particles, peer: str, **kw) -> dict:
    row = {"case": case, "particles": particles, "peer": peer, "ours_steps_per_s": None, "peer_steps_per_s": None,
           "ratio": None, "ours_iterations": None, "peer_iterations": None, "accuracy": None}
    row.update(kw)
    return row


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--splash-worker"]:
        return splash_worker(argv[1], int(argv[2]), int(argv[3]))
    if argv[:1] == ["--pysph-worker"]:
        return pysph_worker(argv[1], float(argv[2]), float(argv[3]), float(argv[4]))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smallest size of each case, few steps (development)")
    ap.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    ap.add_argument("--budget", type=float, default=900.0,
                    help="wall-clock bound for the whole run [s] (default 900): a size predicted not to fit is skipped")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--becker", type=float, default=0.05,
                    help="SPlisHSPlasH Becker & Teschner 2007 cohesion coefficient (its default: 0.05)")
    ap.add_argument("--no-pysph", action="store_true", help="leave PySPH out of the dam break")
    ap.add_argument("--json", type=Path, default=ROOT / "bench" / "peers.json")
    args = ap.parse_args(argv)
    if args.threads < 1 or args.warmup < 1:
        ap.error("allowed: --threads >= 1, --warmup >= 1")
    os.environ["OMP_NUM_THREADS"] = str(args.threads)
    begin = time.perf_counter()
    deadline = begin + args.budget
    machine = {"cpu": cpu_model(), "cores": os.cpu_count(), "threads": args.threads, "git": git_hash(),
               "python": platform.python_version(), "loadavg_1min": _loadavg(), "quick": args.quick,
               "omp_wait_policy_peers": peer_env(args.threads)["OMP_WAIT_POLICY"],
               "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    print(f"# {machine['cpu']}, {machine['cores']} cores, {args.threads} threads each, git {machine['git'][:12]}, "
          f"load {machine['loadavg_1min']}", flush=True)
    splash_why = splash_available(args.threads)
    if splash_why:
        print(f"# SPlisHSPlasH: {splash_why}")
    pysph_why = None
    if "dambreak" in args.cases:
        pysph_why = "left out (--no-pysph)" if args.no_pysph else pysph_available()
        if pysph_why:
            print(f"# PySPH: {pysph_why}")
    rows: list[dict] = []

    def emit(row: dict) -> None:
        row["machine"] = machine
        rows.append(row)
        print_table([row], header=len(rows) == 1)
        atomic_write_json(args.json, rows)  # after every row: a partial run is kept

    rate_est: dict[str, float] = {}  # ours particle-steps/s of the last size per case (ours is the slow one)
    for case in args.cases:
        cfg = CASES[case]
        peer_name = "SPlisHSPlasH DFSPH" + ("+Becker07" if case != "dambreak" else "")
        for side in cfg["quick_sides"] if args.quick else cfg["sides"]:
            n = side ** cfg["dim"] if case != "dambreak" else 2 * side * side
            steps = steps_for(case, n, args.quick)
            common = {"steps": steps, "dt": cfg["dt"], "dx": cfg["dx"]}
            left = deadline - time.perf_counter()
            # ours dominates: its rate from the previous size of the case (2D dam break: + walls), 1e5 a priori
            est = (steps + args.warmup) * n / rate_est.get(case, 1e5) * 1.3 + 20
            if est > left:
                emit(empty_row(case, n, peer_name, skipped=f"estimated {est:.0f} s for ours, {left:.0f} s of "
                               f"--budget left", **common))
                continue
            o = ours(case, side, steps, args.warmup, args.threads)
            rate_est[case] = o["steps_per_s"]
            p, why = None, splash_why
            if not why:
                try:
                    p = splash(case, side, steps, args.warmup, args.threads, args.becker,
                               timeout=max(60.0, deadline - time.perf_counter()))
                except (RuntimeError, subprocess.TimeoutExpired) as err:
                    why = str(err)
            fixed = o["dt_min"] >= cfg["dt"] * (1 - 1e-12) and o["dt_max"] <= cfg["dt"] * (1 + 1e-12)
            acc_o = accuracy(case, o["positions"], o["t_end"], side, o["x0_min"])
            emit(empty_row(
                case, o["particles"], peer_name, ours_steps_per_s=o["steps_per_s"],
                peer_steps_per_s=p["steps_per_s"] if p else None,
                ratio=o["steps_per_s"] / p["steps_per_s"] if p else None, ours_iterations=o["iterations"],
                peer_iterations=p["iterations"] if p else None,
                accuracy={"ours": acc_o, "peer": accuracy(case, p["positions"], p["t_end"], side, p["x0_min"])
                          if p else None},
                peer_particles=p["particles"] if p else None, ours_dt_fixed=fixed,
                ours_neighbours_kernel=o["neighbours_kernel"], ours_neighbours_rc=o["neighbours_rc"],
                ours=strip(o), peer_detail=strip(p), peer_error=why, **common))
            if p and p["particles"] != o["particles"]:
                print(f"#   note: particle counts differ: ours {o['particles']}, peer {p['particles']}")
            if not fixed:
                print(f"#   note: our Δt left the fixed value: {o['dt_min']:.3e}..{o['dt_max']:.3e}")
            if why:
                print(f"#   SPlisHSPlasH: {why}")
        if case == "dambreak":
            ref = next((r for r in rows if r["case"] == "dambreak" and r.get("ours")), None)
            a = cfg["sides"][0] * cfg["dx"]
            tf = (steps_for(case, 0, args.quick) + args.warmup) * cfg["dt"]
            for scheme in ("sisph", "iisph"):
                name = f"PySPH {scheme.upper()} --openmp"
                if pysph_why:
                    emit(empty_row(case, None, name, skipped=pysph_why))
                    continue
                left = deadline - time.perf_counter()
                if left < 60:
                    emit(empty_row(case, None, name, skipped=f"{left:.0f} s of --budget left"))
                    continue
                try:
                    q = pysph(scheme, cfg["dx"], cfg["dt"], tf, args.threads, timeout=max(60.0, left))
                except (RuntimeError, subprocess.TimeoutExpired) as err:
                    emit(empty_row(case, None, name, skipped=str(err)[-300:]))
                    continue
                ours_rate = ref["ours_steps_per_s"] if ref else None
                emit(empty_row(
                    case, q["particles"], name, ours_steps_per_s=ours_rate, peer_steps_per_s=q["steps_per_s"],
                    ratio=ours_rate / q["steps_per_s"] if ours_rate else None,
                    ours_iterations=ref["ours_iterations"] if ref else None,
                    peer_iterations=None,  # PySPH does not expose its SISPH/IISPH iteration count
                    accuracy={"ours": ref["accuracy"]["ours"] if ref else None,
                              "peer": accuracy(case, q["positions"], q["t_end"], cfg["sides"][0], q["x0_min"])},
                    peer_detail=strip(q), steps=q["steps"], dt=q["dt"], dx=cfg["dx"], column_width=a))
    print(f"# total {time.perf_counter() - begin:.0f} s. p-s/s = particle-steps/s (liquid particles x timed steps / "
          f"stepping wall); ratio = ours/peer; it = pressure-solver iterations per step (ours: PCG, Jacobi or "
          f"multigrid by size, SPlisHSPlasH: DFSPH density solver, PySPH: not exposed); nn = our mean kernel "
          f"neighbours (SPlisHSPlasH "
          f"2D ~9-10, 3D ~25-27); JSON: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
