"""The one place validation workers start Taichi: ``init(arch, precision)``, called inside each worker.

``ti.init`` must run in the process that uses the engine, before any field is made, never at import
time (architecture.md, "Taichi habits"). Every worker calls this hook first, whether or not its case
uses Taichi, so a case behaves the same on a laptop and on a cluster node.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

ARCHES: tuple[str, ...] = ("cpu", "gpu")
PRECISIONS: tuple[str, ...] = ("f32", "f64")


@dataclass(frozen=True)
class ArchInfo:
    """What a case's ``simulate(params, outdir, arch_info)`` is told about where it runs."""

    arch: str  # requested: "cpu" or "gpu"
    precision: str  # "f32" or "f64" (Taichi's default_fp)
    backend: str  # the backend Taichi actually started on, e.g. "x64", "cuda"
    threads: int | None  # CPU threads Taichi may use (None: Taichi's default)

    def to_dict(self) -> dict:
        return asdict(self)


def check(arch: str, precision: str) -> None:
    if arch not in ARCHES:
        raise ValueError(f"arch {arch!r} not allowed; allowed: {', '.join(ARCHES)}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision {precision!r} not allowed; allowed: {', '.join(PRECISIONS)}")


def init(arch: str = "cpu", precision: str = "f64", threads: int | None = None) -> ArchInfo:
    """``ti.init(arch=ti.cpu|ti.gpu, default_fp=ti.f32|ti.f64, random_seed=0)``; return what started.

    Raises RuntimeError if ``arch="gpu"`` was asked for and Taichi fell back to the CPU: a validation
    result labelled gpu must have run on one.
    """
    check(arch, precision)
    from taichi_isph import runtime

    backend = runtime.init(arch, precision, threads)
    return ArchInfo(arch=arch, precision=precision, backend=backend, threads=threads)
