"""Finding case modules: validation/*.py that define NAME and simulate, plus registered extras.

Extras come from ``case_modules=`` arguments (a module object or a reference string) or from the
environment variable ``TAICHI_ISPH_EXTRA_CASES`` (references separated by ``os.pathsep``). A reference
is a dotted module name (``validation.contact_angle``) or a path to a ``.py`` file; a ``Run`` carries it
so that a worker process (or a cluster node) imports the very same module.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import pkgutil
import sys
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType

EXTRA_ENV = "TAICHI_ISPH_EXTRA_CASES"
PACKAGE = "validation"
# infrastructure modules of this package: never cases, never imported by discovery
INFRASTRUCTURE = frozenset({"protocol", "registry", "runner", "runtime", "run_one", "cli", "atomic"})

_loaded: dict[str, ModuleType] = {}


def is_case(module: ModuleType) -> bool:
    return hasattr(module, "NAME") and callable(getattr(module, "simulate", None))


def module_ref(module: ModuleType) -> str:
    """The reference a worker can load ``module`` from: its dotted name inside validation/, else its file."""
    name = module.__name__
    if name.startswith(PACKAGE + ".") or not getattr(module, "__file__", None):
        return name
    return str(Path(module.__file__).resolve())


def load(ref: str) -> ModuleType:
    """Import a case module from a dotted name or a .py path (cached per reference)."""
    if ref in _loaded:
        return _loaded[ref]
    if ref.endswith(".py") or os.sep in ref:
        path = Path(ref).resolve()
        if not path.is_file():
            raise ValueError(f"case module file {ref!r} does not exist")
        name = f"_isph_case_{path.stem}_{hashlib.sha1(str(path).encode()).hexdigest()[:8]}"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # dataclasses resolve annotations through sys.modules
        try:
            spec.loader.exec_module(module)
        except BaseException:
            sys.modules.pop(name, None)
            raise
    else:
        module = importlib.import_module(ref)
    _loaded[ref] = module
    return module


def register(module: ModuleType) -> str:
    """Make an already imported module loadable by its reference in this process; return the reference."""
    ref = module_ref(module)
    _loaded.setdefault(ref, module)
    return ref


def builtin_refs() -> list[str]:
    pkg = importlib.import_module(PACKAGE)
    return [
        f"{PACKAGE}.{m.name}"
        for m in pkgutil.iter_modules(pkg.__path__)
        if not m.ispkg and not m.name.startswith("_") and m.name not in INFRASTRUCTURE
    ]


def extra_refs() -> list[str]:
    return [r for r in os.environ.get(EXTRA_ENV, "").split(os.pathsep) if r.strip()]


def discover(case_modules: Mapping | None = None, errors: dict | None = None) -> dict[str, str]:
    """{case name: module reference} of every case: validation/*.py, the env extras, then ``case_modules``.

    A module that fails to import is left out; if ``errors`` is a dict, ``errors[ref] = exception``.
    """
    found: dict[str, str] = {}
    for ref in builtin_refs() + extra_refs():
        try:
            module = load(ref)
        except Exception as exc:  # noqa: BLE001 - a broken case must not hide the others
            if errors is not None:
                errors[ref] = exc
            continue
        if is_case(module):
            found[module.NAME] = ref
    found.update(resolve_case_modules(case_modules))
    return found


def resolve_case_modules(case_modules: Mapping | None) -> dict[str, str]:
    """{name: reference} from {name: module object or reference string}."""
    out = {}
    for name, mod in (case_modules or {}).items():
        out[name] = register(mod) if isinstance(mod, ModuleType) else str(mod)
    return out
