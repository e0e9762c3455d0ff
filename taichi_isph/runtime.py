"""Taichi initialisation: the one place where arch and precision are chosen (entry points only)."""

import os

ARCHES = ("cpu", "gpu")
PRECISIONS = ("f32", "f64")


def init(arch: str = "cpu", precision: str = "f64", threads: int | None = None, quiet: bool = True) -> str:
    """``ti.init`` with the engine's conventions; returns the backend Taichi started on (e.g. "x64",
    "cuda"). ``gpu`` picks CUDA/Vulkan/Metal as Taichi finds them and raises RuntimeError if Taichi
    fell back to the CPU (a result labelled gpu must have run on one)."""
    if arch not in ARCHES:
        raise ValueError(f"arch={arch!r} not allowed; allowed: {list(ARCHES)}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision={precision!r} not allowed; allowed: {list(PRECISIONS)}")
    import taichi as ti

    kw = {}
    if arch == "cpu":
        threads = threads or int(os.environ.get("TAICHI_ISPH_THREADS", "0")) or os.cpu_count() or 1
        kw["cpu_max_num_threads"] = threads
    ti.init(arch=ti.cpu if arch == "cpu" else ti.gpu,
            default_fp=ti.f64 if precision == "f64" else ti.f32,
            random_seed=0, log_level=ti.WARN if quiet else ti.INFO, **kw)
    backend = str(ti.lang.impl.current_cfg().arch).removeprefix("Arch.")
    if arch == "gpu" and on_cpu():
        raise RuntimeError(f"arch=gpu requested but Taichi started on {backend}: no usable GPU")
    return backend


def on_cpu() -> bool:
    """Whether the initialised Taichi runs on a CPU backend: there serial tasks pay (a thread pool's dispatch
    costs more than a small loop) and are deterministic; on a GPU a serial task is one thread."""
    import taichi as ti

    return ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64)
