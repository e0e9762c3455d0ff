"""Engine throughput benchmark: free drops in 2D and 3D, particle-steps per second (``make bench``).

For each size a lattice drop (``geometry.ball``) with the parameters of ``calibration.drop_params`` (engine
defaults: profile "smooth", r_c = 6 dx, h = 2 dx; dx = 1e-5 m, σ = 0.072 N/m) is built, 3 warm-up steps are
run (Taichi compiles on the first call) and then K timed steps, K chosen from the first timed step so that a
size runs for ≥ ``--target-seconds`` (and ≥ 5 steps). Each row also reports the neighbour counts, the CG
iterations, the memory of every Taichi field of the Simulation per particle and, as a yardstick, the time of a
NumPy copy of that many bytes (the step time in units of "copies of the whole state"), the time and achieved
bandwidth of one CG matrix–vector product against a NumPy copy moving as many bytes (and a 256 MB one), and,
below the table, the least-squares exponent of the cost per step against N over the 3D sizes that ran.

With ``--ppe-coefficients on_the_fly`` the pressure solver recomputes its coefficients B_ij in every CG
product instead of storing them (SimParams.ppe_coefficients): 3.6 KB less per particle in 3D, for flops.

    python bench/engine.py [--quick] [--arch cpu|gpu] [--precision f32|f64] [--threads N]
                           [--sizes 2d:1e4 3d:1e5 ...] [--json bench/results.json] [--budget 600] [--profile]
                           [--ppe-coefficients stored|stored_f32|on_the_fly] [--preconditioner auto|jacobi|multigrid]

The PPE column says how each size solved its pressure: ``serial`` (one serial Jacobi-PCG kernel, small
systems), ``jacobi`` (parallel Jacobi-PCG) or ``multigrid`` (parallel CG with the aggregation-multigrid V-cycle);
it is ``PressureProjection.method`` after the last timed step.

See bench/README.md.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from taichi_isph.io import atomic_write_json

ROOT = Path(__file__).resolve().parents[1]
DX = 1.0e-5
SIGMA = 0.072
FULL_SIZES = [(2, 10_000), (2, 100_000), (3, 10_000), (3, 30_000), (3, 100_000), (3, 1_000_000)]
QUICK_SIZES = [(2, 10_000), (3, 10_000)]
MEMORY_HEADROOM = 0.7  # use at most this fraction of MemAvailable
PROBE_ABOVE = 200_000  # a first size of a dimension above this N gets its memory estimated by a probe


# --------------------------------------------------------------------------------------------------
# field accounting
# --------------------------------------------------------------------------------------------------
def _field_bytes(f) -> int:
    """Bytes of one Taichi field: prod(shape) × dtype size × components (struct fields: their members)."""
    import taichi as ti
    from taichi.lang.struct import StructField
    from taichi.lang.util import to_numpy_type

    if isinstance(f, StructField):
        return sum(_field_bytes(f.get_member_field(k)) for k in f.keys)
    count = math.prod(f.shape) if f.shape else 1
    comps = f.n * f.m if isinstance(f, ti.MatrixField) else 1
    return count * comps * np.dtype(to_numpy_type(f.dtype)).itemsize


def taichi_fields(root) -> dict[str, object]:
    """Every distinct ``ti.Field`` reachable from ``root`` through attributes of engine objects.

    Walks ``__dict__`` of objects defined in ``taichi_isph`` (Particles, NeighbourList, PressureProjection,
    PairwiseForce, ...) and of lists/tuples/dicts inside them; each field is counted once (by identity),
    under the first attribute path that reaches it.
    """
    import taichi as ti

    found: dict[int, tuple[str, object]] = {}
    seen: set[int] = set()

    def walk(obj, path: str) -> None:
        if isinstance(obj, ti.Field):
            found.setdefault(id(obj), (path, obj))
            return
        if id(obj) in seen or isinstance(obj, type):
            return
        seen.add(id(obj))
        if isinstance(obj, dict):
            for k, v in obj.items():
                walk(v, f"{path}[{k!r}]")
        elif isinstance(obj, list | tuple):
            for k, v in enumerate(obj):
                walk(v, f"{path}[{k}]")
        elif type(obj).__module__.startswith("taichi_isph") and hasattr(obj, "__dict__"):
            for k, v in vars(obj).items():
                walk(v, f"{path}.{k}")

    walk(root, "sim")
    return {path: f for path, f in found.values()}


def field_memory(sim) -> tuple[int, dict[str, int]]:
    fields = taichi_fields(sim)
    sizes = {path: _field_bytes(f) for path, f in fields.items()}
    return sum(sizes.values()), sizes


# --------------------------------------------------------------------------------------------------
# machine
# --------------------------------------------------------------------------------------------------
def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def mem_available() -> int | None:
    """MemAvailable from /proc/meminfo [bytes], None where unknown."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _loadavg() -> float | None:
    """1-minute load average (the benchmark shares the machine: > cores means contended timings)."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


def git_hash() -> str:
    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", "--no-optional-locks", *args], cwd=ROOT, capture_output=True,
                              text=True, timeout=20, check=False)

    try:
        head = git("rev-parse", "HEAD")
        if head.returncode != 0:
            return "unknown"
        dirty = git("diff-index", "--quiet", "HEAD", "--").returncode != 0
        return head.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def machine_info(args) -> dict:
    import taichi as ti

    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {"cpu": cpu_model(), "cores": os.cpu_count(), "cores_usable": usable, "arch": args.arch,
            "precision": args.precision, "threads": args.threads if args.arch == "cpu" else None,
            "taichi": ".".join(map(str, ti.__version__)), "numpy": np.__version__,
            "python": platform.python_version(), "git": git_hash(), "kernel_profiler": bool(args.profile),
            "mem_available_bytes": mem_available(), "loadavg_1min": _loadavg(),
            "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


# --------------------------------------------------------------------------------------------------
# one size
# --------------------------------------------------------------------------------------------------
def drop_radius(dim: int, n: float) -> float:
    """Radius [m] of a lattice ball of about ``n`` particles of spacing DX."""
    if dim == 2:
        return math.sqrt(n / math.pi) * DX
    return (3.0 * n / (4.0 * math.pi)) ** (1.0 / 3.0) * DX


def make_case(dim: int, target: float, ppe_coefficients: str = "stored", preconditioner: str = "auto"):
    from taichi_isph import geometry
    from taichi_isph.calibration import drop_params

    radius = drop_radius(dim, target)
    params = drop_params(dim, radius, DX, sigma=SIGMA, ppe_coefficients=ppe_coefficients,
                         cg_preconditioner=preconditioner)
    x = geometry.ball(np.asarray(params.domain_hi) / 2.0, radius, DX)
    return params, x, radius


COPY_CHUNK = 1 << 30  # larger copies are timed on 1 GiB and scaled linearly (DRAM speed is reached far below)


def copy_time(nbytes: int, repeats: int = 5) -> float:
    """Best-of-``repeats`` wall time of ``np.copyto`` between two preallocated, touched arrays; above
    COPY_CHUNK the time of a COPY_CHUNK copy × nbytes / COPY_CHUNK (so that 3D 1e6, 9 GiB of fields, does not
    need 18 GiB for the yardstick)."""
    if nbytes > COPY_CHUNK:
        return copy_time(COPY_CHUNK, repeats) * nbytes / COPY_CHUNK
    src = np.ones(nbytes, dtype=np.uint8)
    dst = np.zeros(nbytes, dtype=np.uint8)
    np.copyto(dst, src)  # page in dst
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        np.copyto(dst, src)
        best = min(best, time.perf_counter() - t0)
    del src, dst
    return best


def init_taichi(args) -> None:
    from taichi_isph import runtime

    if args.profile:
        os.environ["TI_KERNEL_PROFILER"] = "1"  # read by ti.init's environment configurator
    runtime.init(args.arch, args.precision, threads=args.threads)


def kernel_profile(top: int = 8) -> list[dict]:
    """The ``top`` kernels by total time since the last clear (Taichi prints this table but does not
    return it, hence the private attributes; an empty list where they are missing)."""
    from taichi.profiler.kernel_profiler import get_default_kernel_profiler

    p = get_default_kernel_profiler()
    try:
        p._update_records()
        p._count_statistics()
        stats = dict(p._statistical_results)
    except AttributeError:
        return []
    total = sum(s.total_time for s in stats.values()) or 1.0
    rows = sorted(({"kernel": k, "calls": s.counter, "total_ms": s.total_time, "share": s.total_time / total}
                   for k, s in stats.items()), key=lambda r: -r["total_ms"])
    return rows[:top]


class OverBudget(Exception):
    """A size whose measured step time does not fit the remaining --budget."""


def run_size(args, dim: int, target: float, deadline: float) -> dict:
    import taichi as ti

    from taichi_isph.particles import LIQUID
    from taichi_isph.simulation import Simulation

    init_taichi(args)
    params, x, radius = make_case(dim, target, args.ppe_coefficients, args.preconditioner)
    row = {"dim": dim, "target_n": int(target), "ppe_coefficients": params.ppe_coefficients,
           "radius_over_dx": radius / DX, "rc_over_dx": params.rc / DX,
           "h_over_dx": params.h / DX, "profile": params.profile, "loadavg_1min": _loadavg()}
    t0 = time.perf_counter()
    sim = Simulation(params, x, np.full(len(x), LIQUID, np.int32))
    del x
    n = sim.n
    for w in range(args.warmup):
        tw = time.perf_counter()
        sim.step()
        ti.sync()
        tw = time.perf_counter() - tw
        need = (args.warmup - 1 - w + args.min_steps) * tw
        # step 0 includes the compilation: its time only counts once it alone overran the budget
        if (w >= 1 or time.perf_counter() > deadline) and time.perf_counter() + need > deadline:
            del sim
            ti.reset()
            raise OverBudget(f"warm-up step took {tw:.1f} s: {args.warmup - 1 - w} more warm-up + "
                             f"{args.min_steps} timed steps (~{need:.0f} s) exceed the --budget")
    row["setup_warmup_s"] = time.perf_counter() - t0
    if args.profile:
        ti.profiler.clear_kernel_profiler_info()

    iters = []
    ti.sync()
    start = time.perf_counter()
    sim.step()
    iters.append(sim.pressure.iterations)
    ti.sync()
    t1 = time.perf_counter() - start
    k = max(args.min_steps, math.ceil(args.target_seconds / max(t1, 1e-9)))
    left = deadline - time.perf_counter()
    k = max(args.min_steps, min(k, int(left / max(t1, 1e-9))))
    for _ in range(k - 1):
        sim.step()
        iters.append(sim.pressure.iterations)
    ti.sync()
    wall = time.perf_counter() - start

    sim.neighbours.build(sim.particles.x, n)  # the cells at the current positions
    nnk = sim.neighbours.nn_kernel.to_numpy()[:n]
    nn = sim.neighbours.count_within(sim.particles.x, n)  # r < r_c: the pairwise force's partners
    total_bytes, per_field = field_memory(sim)
    capacity = sim.particles.capacity
    bpp = total_bytes / capacity
    row.update(
        n=n, capacity=capacity, steps=k, wall_s=wall, first_step_s=t1, ms_per_step=1e3 * wall / k,
        particle_steps_per_s=n * k / wall, nn_mean=float(nn.mean()), nn_kernel_mean=float(nnk.mean()),
        nn_kernel_max=int(nnk.max()), neighbour_capacity=sim.neighbours.neighbour_capacity,
        cells=sim.neighbours.total_cells, cg_iterations_mean=float(np.mean(iters)),
        ppe_solver=sim.pressure.method,
        cg_iterations_min=int(min(iters)), cg_iterations_max=int(max(iters)), dt_s=sim.dt,
        dt_limit=sim.timestep.binding, field_bytes=total_bytes, bytes_per_particle=bpp,
        field_bytes_by_name=per_field)
    if args.profile:
        row["kernel_profile"] = kernel_profile()
    row.update(matvec_time(sim, n, args))
    del sim, nn, nnk
    ti.reset()  # free the Taichi fields before the copy arrays are allocated

    state = int(round(n * bpp))
    row["state_bytes"] = state
    row["copy_s"] = copy_time(state)
    row["step_over_copy"] = (wall / k) / row["copy_s"]
    # the matvec's traffic against a copy that moves as many bytes (reads half, writes half), same run
    half = max(row["matvec_bytes"] // 2, 1)
    row["matvec_copy_s"] = copy_time(half)
    row["copy_bandwidth_gbs"] = 2 * half / row["matvec_copy_s"] / 1e9
    row["matvec_over_copy_bandwidth"] = row["matvec_bandwidth_gbs"] / row["copy_bandwidth_gbs"]
    if "serial_matvec_s" in row:  # both single-threaded: the serial solve's product against np.copyto
        row["serial_matvec_over_copy_bandwidth"] = row["serial_matvec_bandwidth_gbs"] / row["copy_bandwidth_gbs"]
    # below ~100 MB the copy runs from the last-level cache: also against a DRAM-sized copy (256 MB)
    big = 256 * 2**20
    row["dram_copy_bandwidth_gbs"] = 2 * big / copy_time(big, repeats=3) / 1e9
    row["matvec_over_dram_copy_bandwidth"] = row["matvec_bandwidth_gbs"] / row["dram_copy_bandwidth_gbs"]
    return row


def matvec_bytes(sim, n: int, fsize: int) -> int:
    """Compulsory memory traffic of one ``PressureProjection._cg_matvec`` (d ← z + βd, then q = A d): per solved
    row solved_i (int32), z_i, d_i read and written, diag_i, row_start_i and nn_kernel_i (int32), q_i written;
    per kernel neighbour nbr_k (int32) and, with stored coefficients, B_k; recomputing them instead reads x_i and
    kind_i (int32) per row. The gathers d_j (on the fly also x_j, kind_j) are counted as cache hits (each is
    read once in the streams above); write-allocate reads are not counted."""
    nnk = sim.neighbours.nn_kernel.to_numpy()[:n]
    solved = sim.pressure.solved.to_numpy()[:n].astype(bool)
    rows = int(solved.sum())
    per_row = 4 + 4 + 4 + 5 * fsize + (0 if sim.pressure.stored else sim.params.dim * fsize + 4)
    from taichi.lang.util import to_numpy_type

    coef_size = np.dtype(to_numpy_type(sim.pressure.B.dtype)).itemsize  # 4 with stored_f32 or at f32
    per_nbr = 4 + (coef_size if sim.pressure.stored else 0)
    return int(rows * per_row + int(nnk[solved].sum()) * per_nbr)


def matvec_time(sim, n: int, args, seconds: float = 0.5) -> dict:
    """Wall time of one CG matrix–vector product (``_cg_matvec``, one kernel launch returning d·q, so with its
    host sync as in the solver), best of batches, after the timed steps (d and q are overwritten; the state
    is not used afterwards) and its achieved bandwidth from :func:`matvec_bytes`."""
    import taichi as ti

    pr = sim.pressure
    fsize = 8 if args.precision == "f64" else 4
    nbytes = matvec_bytes(sim, n, fsize)
    pr._cg_matvec(n, 0.0)
    ti.sync()
    t0 = time.perf_counter()
    pr._cg_matvec(n, 0.0)
    one = time.perf_counter() - t0
    reps = max(3, min(200, int(seconds / max(one, 1e-9) / 3)))
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(reps):
            pr._cg_matvec(n, 0.0)
        ti.sync()
        best = min(best, (time.perf_counter() - t0) / reps)
    out = {"matvec_s": best, "matvec_bytes": nbytes, "matvec_bandwidth_gbs": nbytes / best / 1e9,
           "matvec_reps": reps}
    if pr.method == "serial":
        # this size solves in one serial task (_cg_serial): its products, timed the same way inside one task
        srep = max(10, min(2000, int(seconds / max(best, 1e-9))))
        pr._cg_matvec_serial(n, 0.0, 1)
        sbest = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            pr._cg_matvec_serial(n, 0.0, srep)
            ti.sync()
            sbest = min(sbest, (time.perf_counter() - t0) / srep)
        out.update(serial_matvec_s=sbest, serial_matvec_bandwidth_gbs=nbytes / sbest / 1e9, serial_matvec_reps=srep)
    return out


# --------------------------------------------------------------------------------------------------
# planning: memory and time estimates before a size is built
# --------------------------------------------------------------------------------------------------
def probe_bytes_per_particle(args, dim: int) -> float:
    """Field bytes per particle of a small drop (no step is run: only field allocation)."""
    import taichi as ti

    from taichi_isph.particles import LIQUID
    from taichi_isph.simulation import Simulation

    init_taichi(args)
    params, x, _ = make_case(dim, 2000, args.ppe_coefficients, args.preconditioner)
    sim = Simulation(params, x, np.full(len(x), LIQUID, np.int32))
    fields = taichi_fields(sim)
    cap = sim.particles.capacity
    per = sum(_field_bytes(f) for f in fields.values() if f.shape and f.shape[0] == cap) / cap
    del sim
    ti.reset()
    return per


def plan(args, dim: int, target: float, done: list[dict], bpp_cache: dict, remaining: float) -> str | None:
    """A reason to skip this size, or None. Memory from the per-particle field bytes; time from the
    largest finished size of the same dimension, scaled linearly in N (a lower bound: the CG iteration
    count grows with the drop diameter)."""
    same = [r for r in done if r.get("dim") == dim and "bytes_per_particle" in r]
    if same:
        bpp_cache[dim] = same[-1]["bytes_per_particle"]
    elif dim not in bpp_cache:
        if target <= PROBE_ABOVE:
            return None  # small enough to build without an estimate
        bpp_cache[dim] = probe_bytes_per_particle(args, dim)
    state = bpp_cache[dim] * target
    # taichi fields + the ball construction (≈ 3 float64 arrays of the bounding lattice), then, after
    # ti.reset, the two copy arrays (each at most COPY_CHUNK): the peak is the larger of the two phases
    lattice = 3 * 8 * dim * target * (2.0**dim / (math.pi if dim == 2 else 4.0 * math.pi / 3.0))
    peak = max(state + lattice, 2 * min(state, COPY_CHUNK))
    avail = mem_available()
    if args.arch == "cpu" and avail is not None and peak > MEMORY_HEADROOM * avail:
        return (f"needs ~{peak / 2**30:.1f} GiB (fields {state / 2**30:.1f} GiB at "
                f"{bpp_cache[dim]:.0f} B/particle, then 2 copy arrays), {avail / 2**30:.1f} GiB available")
    same = [r for r in done if r.get("dim") == dim and "ms_per_step" in r]
    if same:
        ref = same[-1]
        step = ref["ms_per_step"] * 1e-3 * target / ref["n"]
        compile_s = max(ref["setup_warmup_s"] - args.warmup * ref["ms_per_step"] * 1e-3, 0.0)
        need = compile_s + (args.warmup + args.min_steps) * step + 2.0 * state / 2e9
        if need > remaining:
            return (f"estimated {need:.0f} s (≈{step:.1f} s/step from N={ref['n']}, {args.warmup} warm-up + "
                    f"{args.min_steps} timed steps), {max(remaining, 0):.0f} s of the --budget left")
    return None


# --------------------------------------------------------------------------------------------------
# output
# --------------------------------------------------------------------------------------------------
COLUMNS = [  # header, key, format
    ("case", None, "{:>4}"), ("N", "n", "{:>9,d}"), ("steps", "steps", "{:>5d}"),
    ("ms/step", "ms_per_step", "{:>10.2f}"), ("part-steps/s", "particle_steps_per_s", "{:>12.3e}"),
    ("nn", "nn_mean", "{:>6.1f}"), ("nn_k", "nn_kernel_mean", "{:>6.1f}"),
    ("PPE", "ppe_solver", "{:>9}"), ("CG it", "cg_iterations_mean", "{:>6.1f}"),
    ("B/part", "bytes_per_particle", "{:>7.0f}"), ("state MB", "state_bytes", "{:>9.1f}"),
    ("copy ms", "copy_s", "{:>8.2f}"),
    ("step/copy", "step_over_copy", "{:>9.1f}"), ("mv ms", "matvec_s", "{:>8.3f}"),
    ("mv GB/s", "matvec_bandwidth_gbs", "{:>7.2f}"), ("copy GB/s", "copy_bandwidth_gbs", "{:>9.2f}"),
    ("mv/copy", "matvec_over_copy_bandwidth", "{:>7.2f}"), ("mv/dram", "matvec_over_dram_copy_bandwidth", "{:>7.2f}"),
    ("smv/copy", "serial_matvec_over_copy_bandwidth", "{:>8.2f}"),
]


def scaling_fit(rows: list[dict], dim: int = 3) -> dict | None:
    """Least-squares exponent of ms/step against N (log-log) over the sizes of ``dim`` that ran, and the same for
    the cost per step per CG iteration (the iteration count grows with the drop diameter)."""
    ran = [r for r in rows if r.get("dim") == dim and "ms_per_step" in r]
    if len(ran) < 2:
        return None
    ln = np.log([r["n"] for r in ran])
    fit = {"dim": dim, "sizes": [r["n"] for r in ran], "points": len(ran),
           "exponent": float(np.polyfit(ln, np.log([r["ms_per_step"] for r in ran]), 1)[0]),
           "exponent_per_cg_iteration": float(np.polyfit(
               ln, np.log([r["ms_per_step"] / max(r["cg_iterations_mean"], 1.0) for r in ran]), 1)[0]),
           "not_run": [{"target_n": r["target_n"], "why": r.get("skipped") or r.get("error")}
                       for r in rows if r.get("dim") == dim and "ms_per_step" not in r]}
    return fit


def format_row(r: dict) -> str:
    case = f"{r['dim']}D"
    if "n" not in r:
        return f"{case:>4}  ~{r['target_n']:,d}: skipped: {r.get('skipped') or r.get('error')}"
    cells = []
    for head, key, fmt in COLUMNS:
        width = max(len(head), len(fmt.format(0) if "d" in fmt else fmt.format(0.0)))
        if key is None:
            val = case
        elif key not in r:  # e.g. the serial solve's product where the solve is parallel
            val = "–"
        elif key == "state_bytes":
            val = fmt.format(r[key] / 1e6)
        elif key in ("copy_s", "matvec_s"):
            val = fmt.format(r[key] * 1e3)
        else:
            val = fmt.format(r[key])
        cells.append(val.rjust(width))
    return "  ".join(cells)


def header() -> str:
    cells = []
    for head, _, fmt in COLUMNS:
        width = max(len(head), len(fmt.format(0) if "d" in fmt else fmt.format(0.0)))
        cells.append(head.rjust(width))
    return "  ".join(cells)


def parse_size(text: str) -> tuple[int, int]:
    """'2d:1e4', '3:1e6', '3D:200000' -> (dim, n)."""
    try:
        d, n = text.lower().split(":")
        dim, count = int(d.rstrip("d")), int(float(n))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"size {text!r} not allowed; allowed: DIMd:N, e.g. 2d:1e4 3d:1e5") from None
    if dim not in (2, 3) or count < 10:
        raise argparse.ArgumentTypeError(f"size {text!r} not allowed; allowed: dim 2 or 3, N >= 10")
    return dim, count


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arch", choices=["cpu", "gpu"], default="cpu")
    ap.add_argument("--precision", choices=["f32", "f64"], default="f64")
    ap.add_argument("--threads", type=int, default=2, help="CPU threads (default 2)")
    ap.add_argument("--quick", action="store_true", help="only the smallest 2D and 3D sizes")
    ap.add_argument("--sizes", nargs="+", type=parse_size, metavar="DIMd:N",
                    help="override the sizes, e.g. --sizes 2d:1e4 3d:1e5")
    ap.add_argument("--json", type=Path, default=ROOT / "bench" / "results.json",
                    help="default bench/results.json")
    ap.add_argument("--ppe-coefficients", choices=["stored", "stored_f32", "on_the_fly"], default="stored",
                    help="PPE coefficients B_ij stored per step (in single precision: stored_f32) or recomputed in "
                         "every CG product (SimParams)")
    ap.add_argument("--preconditioner", choices=["auto", "jacobi", "multigrid"], default="auto",
                    help="CG preconditioner of the parallel PPE solve (SimParams.cg_preconditioner)")
    ap.add_argument("--target-seconds", type=float, default=3.0, help="timed wall per size (default 3 s)")
    ap.add_argument("--min-steps", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--budget", type=float, default=600.0,
                    help="wall-clock bound for the whole run [s]; a size predicted not to fit is skipped")
    ap.add_argument("--profile", action="store_true",
                    help="enable Taichi's kernel profiler (adds per-kernel sync: timings are then not clean)")
    args = ap.parse_args(argv)
    if args.threads < 1 or args.min_steps < 1 or args.warmup < 0:
        ap.error("allowed: --threads >= 1, --min-steps >= 1, --warmup >= 0")

    sizes = args.sizes or (QUICK_SIZES if args.quick else FULL_SIZES)
    sizes = sorted(sizes)  # by dimension, then N: each size's estimate comes from a smaller one
    begin = time.perf_counter()
    deadline = begin + args.budget
    machine = machine_info(args)
    print(f"# {machine['cpu']}, {machine['cores']} cores, arch={args.arch}, {args.precision}, "
          f"threads={machine['threads']}, taichi {machine['taichi']}, numpy {machine['numpy']}, "
          f"git {machine['git'][:12]}", flush=True)
    rows: list[dict] = []
    bpp_cache: dict[int, float] = {}
    failed = False
    print(header(), flush=True)
    for dim, target in sizes:
        reason = plan(args, dim, target, rows, bpp_cache, deadline - time.perf_counter())
        if reason:
            row = {"dim": dim, "target_n": target, "skipped": reason}
        else:
            try:
                row = run_size(args, dim, target, deadline)
            except OverBudget as err:
                row = {"dim": dim, "target_n": target, "skipped": str(err)}
            except (MemoryError, OverflowError, RuntimeError, FloatingPointError) as err:
                failed = True
                row = {"dim": dim, "target_n": target, "error": f"{type(err).__name__}: {err}"}
        rows.append(row)
        print(format_row(row), flush=True)
        atomic_write_json(args.json, {"machine": machine, "rows": rows, "fit": scaling_fit(rows)})  # partial runs kept
    fit = scaling_fit(rows)
    print(f"# total {time.perf_counter() - begin:.0f} s; step/copy = ms/step / (np.copyto of N x B/part "
          f"bytes, best of 5); mv = one CG matvec (_cg_matvec, compulsory bytes / best time); mv/copy = its "
          f"bandwidth / np.copyto's moving as many bytes (single-threaded), same run; mv/dram = the same against "
          f"a 256 MB copy (DRAM); smv/copy = the serial solve's product (_cg_matvec_serial: the products as _cg_serial "
          f"runs them, in one task, no launch each) against the same copy, where this size solves serially; "
          f"JSON: {args.json}")
    if fit:
        print(f"# 3D cost per step ∝ N^{fit['exponent']:.3f} (least squares over N = "
              f"{', '.join(f'{v:,d}' for v in fit['sizes'])}); per CG iteration ∝ N^"
              f"{fit['exponent_per_cg_iteration']:.3f}" + "".join(
                  f"; ~{m['target_n']:,d} not run: {m['why']}" for m in fit["not_run"]))
    else:
        print("# 3D scaling fit: fewer than 2 3D sizes ran")
    if args.profile:
        for r in rows:
            for k in r.get("kernel_profile", []):
                print(f"#   {r['dim']}D N={r['n']:>9,d}  {k['share']:6.1%}  {k['calls']:>6d} calls  "
                      f"{k['kernel']}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
