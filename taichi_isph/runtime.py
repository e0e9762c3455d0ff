"""Taichi initialisation: the one place where arch and precision are chosen (entry points only)."""

import ast
import os
from pathlib import Path

ARCHES = ("cpu", "gpu")
PRECISIONS = ("f32", "f64")


def init(arch: str = "cpu", precision: str = "f64", threads: int | None = None, quiet: bool = True,
         serial_loops: bool | str | None = None) -> str:
    """``ti.init`` with the engine's conventions; returns the backend Taichi started on (e.g. "x64",
    "cuda"). ``gpu`` picks CUDA/Vulkan/Metal as Taichi finds them and raises RuntimeError if Taichi
    fell back to the CPU (a result labelled gpu must have run on one).

    ``serial_loops`` (CPU only): which range and ndrange loops of the kernels compiled from now on run on the
    calling thread (``serialize_loops``): ``"all"`` (or True; the default with one thread), ``"light"`` (the
    loops without an inner loop; the default with more threads) or ``"none"`` (or False)."""
    if arch not in ARCHES:
        raise ValueError(f"arch={arch!r} not allowed; allowed: {list(ARCHES)}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision={precision!r} not allowed; allowed: {list(PRECISIONS)}")
    import taichi as ti

    kw = {}
    if arch == "cpu":
        threads = threads or int(os.environ.get("TAICHI_ISPH_THREADS", "0")) or os.cpu_count() or 1
        kw["cpu_max_num_threads"] = threads
    if serial_loops is None:
        serial_loops = "all" if threads == 1 else "light"
    serialize_loops(serial_loops if arch == "cpu" else "none")
    compile_for(None)
    ti.init(arch=ti.cpu if arch == "cpu" else ti.gpu,
            default_fp=ti.f64 if precision == "f64" else ti.f32,
            random_seed=0, log_level=ti.WARN if quiet else ti.INFO, **kw)
    backend = str(ti.lang.impl.current_cfg().arch).removeprefix("Arch.")
    if arch == "gpu" and on_cpu():
        raise RuntimeError(f"arch=gpu requested but Taichi started on {backend}: no usable GPU")
    return backend


def threads_per_process(processes: int) -> int:
    """The CPU threads each of ``processes`` concurrent processes may use: its share of the cores, at least 1."""
    return max(1, (os.cpu_count() or 1) // processes)


def on_cpu() -> bool:
    """Whether the initialised Taichi runs on a CPU backend: there serial tasks pay (a thread pool's dispatch
    costs more than a small loop) and are deterministic; on a GPU a serial task is one thread."""
    import taichi as ti

    return ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64)


SERIAL_MODES = ("all", "light", "none")
# Below this many particles "light" serializes every loop. Measured at 2 threads (2026-12-23, the peer table's 2D
# square drop, ms per step, all serial / light / all parallel): 1,600: 3.0–3.1 / 3.4–4.4 / 3.9–6.5; 6,400:
# 10.9–11.0 / 9.1–12.9 / 9.3–14.5; 25,600: 55–57 / 33–39 / 33–36 (bench/README.md). With more threads the
# crossover may lie lower (not measured: this machine has two cores).
SERIAL_BELOW = 8000
_SERIAL = {"mode": "none", "patched": False, "particles": None}
_LOOPY: dict[str, tuple[set, set]] = {}  # source file -> (functions with a runtime loop, (function, callee) pairs)
_LOOPY_NAMES: set = set()                # _loopy_names() over the files in _LOOPY, updated by _scan
_ENGINE_FILES = tuple(sorted(str(q) for q in Path(__file__).parent.glob("*.py")))


def serialize_loops(mode: bool | str) -> None:
    """Which range and ndrange loops of the kernels compiled from now on run as serial tasks (as
    ``ti.loop_config(serialize=True)`` would make them): ``"all"`` (True), ``"light"``, ``"none"`` (False).

    Why: Taichi's CPU backend hands every parallel loop to its thread pool and waits for it on a condition
    variable, even with one thread: ≈ 30–100 µs per loop on this project's 2-core VMs, where four loops serialized
    in one kernel cost no more than its launch (bench/README.md, the optimisation log), and a step has ~40
    loops, most of them a few arithmetic operations per particle. ``"all"`` suits a one-thread run (every
    validation worker, a sweep of one-thread processes): it gains nothing from the pool. ``"light"`` keeps the
    pool for the loops that walk neighbours (a loop with an inner runtime loop, written in it or in an engine
    function that it calls: ``_is_heavy``) and runs the rest inline, and every loop of a system below
    SERIAL_BELOW particles (``compile_for``). Serial and parallel loops give the same
    results (a parallel loop's float reductions may sum in another order). Done by wrapping Taichi's for-loop
    builder (taichi 1.7's ``ASTTransformer.build_For``), because a directive before each of the engine's loops
    would be one more line per loop; where that internal is missing it warns and leaves the loops parallel."""
    mode = {True: "all", False: "none"}.get(mode, mode)
    if mode not in SERIAL_MODES:
        raise ValueError(f"serial_loops={mode!r} not allowed; allowed: {list(SERIAL_MODES)} or True/False")
    _SERIAL["mode"] = mode
    if mode == "none" or _SERIAL["patched"]:
        return
    try:
        from taichi.lang import misc
        from taichi.lang.ast.ast_transformer import ASTTransformer

        build_for = ASTTransformer.build_For
    except (ImportError, AttributeError) as e:  # another Taichi's internals
        import warnings

        warnings.warn(f"serial loops not available with this Taichi ({e}); loops stay parallel", stacklevel=2)
        return

    def build_for_serial(ctx, node):
        # range and ndrange loops only, as build_For tells them apart: a ti.static loop is unrolled, and Taichi
        # cannot serialize a struct-for (a loop over a field's cells; it warns and runs it in parallel)
        if _SERIAL["mode"] != "none":
            kind = ASTTransformer.get_decorator(ctx, node.iter)
            inner = ASTTransformer.get_decorator(ctx, node.iter.args[0]) if kind and len(node.iter.args) == 1 else ""
            is_range = isinstance(node.iter, ast.Call) and isinstance(node.iter.func, ast.Name) \
                and node.iter.func.id == "range"
            if (kind == "ndrange" or (kind == "grouped" and inner == "ndrange") or (kind == "" and is_range)) \
                    and _serial(node, getattr(ctx, "file", None)):
                misc._serialize()
        return build_for(ctx, node)

    ASTTransformer.build_For = staticmethod(build_for_serial)
    _SERIAL["patched"] = True


def compile_for(particles: int | None) -> None:
    """The kernels compiled from now on are for a system of ``particles`` (None: unknown). In ``"light"`` mode a
    system below SERIAL_BELOW particles gets every loop serial: there even the neighbour walks gain less from the
    pool than its dispatch costs. Called by each Simulation (its kernels compile at its first step)."""
    _SERIAL["particles"] = particles


def _serial(node: ast.For, path: str | None) -> bool:
    """Whether the range loop ``node`` (in source file ``path``) compiles as a serial task in the present mode."""
    mode, n = _SERIAL["mode"], _SERIAL["particles"]
    if mode == "light" and n is not None and n < SERIAL_BELOW:
        return True
    return mode == "all" or (mode == "light" and not _is_heavy(node, path))


def loops_serial() -> str:
    """Which loops of the kernels compiled now run as serial tasks: "all", "light" or "none" (``serialize_loops``)."""
    return _SERIAL["mode"]


def _is_static(it: ast.expr) -> bool:
    """``ti.static(...)`` / ``static(...)``: a loop that Taichi unrolls at compile time."""
    f = it.func if isinstance(it, ast.Call) else None
    return (isinstance(f, ast.Attribute) and f.attr == "static") or (isinstance(f, ast.Name) and f.id == "static")


def _callee(call: ast.Call) -> str | None:
    f = call.func
    return f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None


def _runtime_loop_or_calls(stmts) -> tuple[bool, set]:
    """Whether ``stmts`` hold a loop that runs at run time (a while, a for not over ti.static), and the names
    they call."""
    loop, calls = False, set()
    for n in (m for s in stmts for m in ast.walk(s)):
        if isinstance(n, ast.While) or (isinstance(n, ast.For) and not _is_static(n.iter)):
            loop = True
        elif isinstance(n, ast.Call) and (name := _callee(n)):
            calls.add(name)
    return loop, calls


def _scan(path: str) -> None:
    """Record, once per source file, which of its functions hold a runtime loop and whom each calls."""
    if path in _LOOPY:
        return
    looping, edges = set(), set()
    try:
        with open(path, encoding="utf-8") as f:
            tree = ast.parse(f.read())
    except (OSError, SyntaxError, ValueError):
        tree = ast.Module(body=[], type_ignores=[])
    for fn in ast.walk(tree):
        if isinstance(fn, ast.FunctionDef):
            loop, calls = _runtime_loop_or_calls(fn.body)
            if loop:
                looping.add(fn.name)
            edges.update((fn.name, c) for c in calls)
    _LOOPY[path] = (looping, edges)
    _LOOPY_NAMES.clear()
    _LOOPY_NAMES.update(_loopy_names())


def _loopy_names() -> set:
    """Names of the functions (in every scanned file) that run a loop, themselves or through what they call:
    a call by such a name counts as an inner loop. A name shared with a loop-free function errs towards the
    thread pool, i.e. towards Taichi's own default."""
    looping = set().union(*(lp for lp, _ in _LOOPY.values()))
    edges = set().union(*(e for _, e in _LOOPY.values()))
    while more := {f for f, c in edges if c in looping} - looping:
        looping |= more
    return looping


def _is_heavy(node: ast.For, path: str | None) -> bool:
    """A loop worth the thread pool: its body has an inner runtime loop, or calls a function that runs one
    (searched in the engine's modules and in the kernel's own file)."""
    for p in (*_ENGINE_FILES, path):
        if p:
            _scan(p)
    loop, calls = _runtime_loop_or_calls(node.body)
    return loop or bool(calls & _LOOPY_NAMES)
