"""Taichi initialisation: the one place where arch and precision are chosen (entry points only)."""

import os

ARCHES = ("cpu", "gpu")
PRECISIONS = ("f32", "f64")


def init(arch: str = "cpu", precision: str = "f64", threads: int | None = None, quiet: bool = True,
         serial_loops: bool | None = None) -> str:
    """``ti.init`` with the engine's conventions; returns the backend Taichi started on (e.g. "x64",
    "cuda"). ``gpu`` picks CUDA/Vulkan/Metal as Taichi finds them and raises RuntimeError if Taichi
    fell back to the CPU (a result labelled gpu must have run on one).

    ``serial_loops`` (CPU only; default: on with one thread): every range and ndrange loop of the kernels
    compiled from now on runs on the calling thread (``serialize_loops``)."""
    if arch not in ARCHES:
        raise ValueError(f"arch={arch!r} not allowed; allowed: {list(ARCHES)}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision={precision!r} not allowed; allowed: {list(PRECISIONS)}")
    import taichi as ti

    kw = {}
    if arch == "cpu":
        threads = threads or int(os.environ.get("TAICHI_ISPH_THREADS", "0")) or os.cpu_count() or 1
        kw["cpu_max_num_threads"] = threads
    serialize_loops(arch == "cpu" and (threads == 1 if serial_loops is None else serial_loops))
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


_SERIAL = {"on": False, "patched": False}


def serialize_loops(on: bool) -> None:
    """Compile every range and ndrange loop as a serial task (as ``ti.loop_config(serialize=True)`` would) from
    now on.

    Why: Taichi's CPU backend hands every parallel loop to its thread pool and waits for it on a condition
    variable, even with one thread: ≈ 100 µs per loop on this project's 2-core VMs, where four loops serialized
    in one kernel cost no more than its launch (bench/README.md, the optimisation log), and a step has ~40
    loops. A one-thread run (every validation worker, a sweep of one-thread processes) gains nothing from the
    pool. The results are bit-identical: one thread runs a parallel loop's blocks in order too. Done by wrapping
    Taichi's for-loop builder (taichi 1.7's ``ASTTransformer.build_For``), because a directive before each of
    the engine's loops would be one more line per loop; where that internal is missing it warns and leaves the
    loops parallel."""
    _SERIAL["on"] = bool(on)
    if not on or _SERIAL["patched"]:
        return
    import ast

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
        if _SERIAL["on"]:
            kind = ASTTransformer.get_decorator(ctx, node.iter)
            inner = ASTTransformer.get_decorator(ctx, node.iter.args[0]) if kind and len(node.iter.args) == 1 else ""
            is_range = isinstance(node.iter, ast.Call) and isinstance(node.iter.func, ast.Name) \
                and node.iter.func.id == "range"
            if kind == "ndrange" or (kind == "grouped" and inner == "ndrange") or (kind == "" and is_range):
                misc._serialize()
        return build_for(ctx, node)

    ASTTransformer.build_For = staticmethod(build_for_serial)
    _SERIAL["patched"] = True


def loops_serial() -> bool:
    """Whether kernels compiled now get serial loops (``serialize_loops``)."""
    return _SERIAL["on"]
