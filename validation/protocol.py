"""The validation-case protocol: what a case module defines, and how its measurements are judged.

A case is one module ``validation/<name>.py`` (or any module registered through
``TAICHI_ISPH_EXTRA_CASES`` / ``case_modules=``, see ``validation.registry``) that defines

==============  =====================================================================================
``__doc__``     the physics in a paragraph and the reference (authors, year, journal, figure/table)
``NAME``        str, the case's name (``results/<NAME>/...``); equal to the module name in validation/
``REFERENCE``   str, the citation
``ASSUMPTIONS`` list[str], each value the paper leaves open, with the reason for our choice
``Params``      a frozen dataclass, every field with a default (the paper's values, SI units in comments)
``TIERS``       {"smoke": {...}, "ci": {...}, "paper": {...}}: overrides of Params fields per tier
``VARIANTS``    optional {tier: [overrides, ...]}: independent runs per tier (default: one run, ``[{}]``);
                a variant dict may carry a ``"label"`` key to name it, else the label is built from its
                overrides (``variant_label``), e.g. ``"theta0=30"``
``simulate``    ``simulate(params, outdir: Path, arch_info) -> {"metrics": {name: number}, "series": {...}}``
``reference``   ``reference(params) -> {metric: expected value}``
``TOLERANCES``  {tier: {metric: Tolerance}}; a metric without a tolerance is reported only. A key
                ``"<label>/<metric>"`` applies to one variant only and wins over the plain ``"<metric>"``
``PAPER``       optional {metric or "<label>/<metric>": the paper's own value}, for the report
``combine``     optional ``combine({label: measured metrics}) -> (measured, expected)``: metrics across the
                variants of a tier (e.g. a convergence check between two resolutions), judged by the
                tolerances ``"combined/<metric>"`` and reported as ``combined/<metric>``
``EVENT_METRICS`` optional set of metric names that are NaN when their event did not happen in the run
                (e.g. the time of a rupture that a short smoke run never reaches)
``figures``     optional ``figures(result: dict, outdir: Path) -> list[Path]``: PNGs from a results dict
                (the ``results/<case>/<tier>.json`` content; series per variant in ``result["series"]``)
==============  =====================================================================================

Resolved parameters of a run: ``Params()`` ← ``TIERS[tier]`` ← the variant's overrides ← user ``--set``.
``check_case(module)`` verifies all of the above and raises ``CaseError`` (a ``ValueError``) listing every
problem; ``compare`` turns measured and expected values into ``Metric`` records.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

TIER_NAMES: tuple[str, ...] = ("smoke", "ci", "paper")
TOLERANCE_KINDS: tuple[str, ...] = ("abs", "rel")
DEFAULT_LABEL = "default"
COMBINED_LABEL = "combined"  # the label of the cross-variant metrics of ``combine``
LABEL_KEY = "label"
_REQUIRED = ("NAME", "REFERENCE", "ASSUMPTIONS", "Params", "TIERS", "simulate", "reference", "TOLERANCES")


class CaseError(ValueError):
    """A case module does not follow the protocol."""


@dataclass(frozen=True)
class Tolerance:
    """An acceptance band around the expected value, with the one-line reason it is this wide.

    ``kind="abs"``: pass if |measured − expected| ≤ value (in the metric's unit);
    ``kind="rel"``: pass if |measured − expected| / |expected| ≤ value.
    """

    kind: str
    value: float
    basis: str

    def __post_init__(self):
        if self.kind not in TOLERANCE_KINDS:
            raise ValueError(f"Tolerance kind {self.kind!r} not allowed; allowed: {list(TOLERANCE_KINDS)}")
        if isinstance(self.value, bool) or not isinstance(self.value, int | float):
            raise ValueError(f"Tolerance value {self.value!r} not allowed; allowed: a number >= 0")
        if not (math.isfinite(self.value) and self.value >= 0):
            raise ValueError(f"Tolerance value {self.value!r} not allowed; allowed: a finite number >= 0")
        if not isinstance(self.basis, str) or not self.basis.strip() or "\n" in self.basis:
            raise ValueError(f"Tolerance basis {self.basis!r} not allowed; allowed: a non-empty single line")

    def to_dict(self) -> dict:
        return {"kind": self.kind, "value": float(self.value), "basis": self.basis}

    @classmethod
    def from_dict(cls, d: Mapping) -> Tolerance:
        return cls(kind=d["kind"], value=d["value"], basis=d["basis"])

    def describe(self) -> str:
        """Short human form: '±2 %' for rel, '±0.01' for abs."""
        if self.kind == "rel":
            return f"±{_g(100.0 * self.value)} %"
        return f"±{_g(self.value)}"


@dataclass(frozen=True)
class Metric:
    """One judged quantity. ``passed`` is None for a reported-only metric (no tolerance)."""

    measured: Any
    expected: float | None
    error: float | None
    tolerance: Tolerance | None
    passed: bool | None
    basis: str
    paper: float | None = None
    error_message: str | None = None

    def to_dict(self) -> dict:
        return {
            "measured": self.measured,
            "expected": self.expected,
            "error": self.error,
            "tolerance": None if self.tolerance is None else self.tolerance.to_dict(),
            "pass": self.passed,
            "basis": self.basis,
            "paper": self.paper,
            "error_message": self.error_message,
        }


def _g(x: float) -> str:
    return f"{x:.4g}"


def _number(x) -> float | None:
    """A real number as float, bools as 0/1; None for anything else."""
    if isinstance(x, bool):
        return float(x)
    if isinstance(x, int | float):
        return float(x)
    try:  # numpy scalars
        import numpy as np

        if isinstance(x, np.generic) and np.ndim(x) == 0 and np.isrealobj(x):
            return float(x)
    except ImportError:  # pragma: no cover
        pass
    return None


def error_of(measured: float, expected: float, kind: str) -> float:
    """measured − expected (abs), or (measured − expected)/expected (rel; ±inf if expected = 0 ≠ measured)."""
    if kind == "abs":
        return measured - expected
    if kind == "rel":
        if expected == 0.0:
            return 0.0 if measured == 0.0 else math.copysign(math.inf, measured)
        return (measured - expected) / expected
    raise ValueError(f"Tolerance kind {kind!r} not allowed; allowed: {list(TOLERANCE_KINDS)}")


def compare_one(measured, expected, tolerance: Tolerance | None, paper=None) -> Metric:
    """Judge one metric. Reported-only if ``tolerance`` is None (error still given, as rel)."""
    m, e = _number(measured), _number(expected)
    kind = tolerance.kind if tolerance is not None else "rel"
    error = None
    if m is not None and e is not None and math.isfinite(m) and math.isfinite(e):
        error = error_of(m, e, kind)
    message = None
    if measured is None:
        message = "not measured"
    elif m is None:
        message = f"measured value {measured!r} is not a number"
    elif not math.isfinite(m):
        message = f"measured value is {m}"
    elif expected is None:
        message = "no expected value from reference()" if tolerance is not None else None
    elif e is None or not math.isfinite(e):
        message = f"expected value {expected!r} is not a finite number"
    passed = None
    if tolerance is not None:
        passed = error is not None and math.isfinite(error) and abs(error) <= tolerance.value
        if not passed and message is None:
            message = f"|error| = {_g(abs(error))} exceeds tolerance {_g(tolerance.value)} ({tolerance.kind})"
    elif message == "not measured":
        message = None  # an unmeasured reported-only metric is not a failure
    return Metric(
        measured=m if m is not None else measured,
        expected=e if e is not None else expected,
        error=error,
        tolerance=tolerance,
        passed=passed,
        basis=tolerance.basis if tolerance is not None else "reported only (no tolerance)",
        paper=_number(paper),
        error_message=message,
    )


def lookup(table: Mapping | None, metric: str, label: str | None):
    """``table["<label>/<metric>"]`` if present, else ``table[metric]``, else None."""
    if not table:
        return None
    if label is not None and f"{label}/{metric}" in table:
        return table[f"{label}/{metric}"]
    return table.get(metric)


def compare(
    measured: Mapping,
    expected: Mapping,
    tolerances: Mapping | None,
    paper: Mapping | None = None,
    label: str | None = None,
) -> dict[str, Metric]:
    """Judge every metric named in ``measured``, ``expected`` or ``tolerances`` (plain names).

    ``label`` selects variant-specific ``"<label>/<metric>"`` entries of ``tolerances`` and ``paper``.
    Keys of the result are the plain metric names (the runner prefixes them with the label).
    """
    names = list(measured)
    names += [n for n in expected if n not in names]
    for key in tolerances or {}:
        plain = key.split("/", 1)[1] if "/" in key and key.split("/", 1)[0] == label else key
        if "/" in plain:
            continue  # another variant's entry
        if plain not in names:
            names.append(plain)
    return {
        n: compare_one(
            measured.get(n), expected.get(n), lookup(tolerances, n, label), lookup(paper, n, label)
        )
        for n in names
    }


# -- variants and parameters -----------------------------------------------------------------------


def _format_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        s = repr(v)
        return s[:-2] if s.endswith(".0") else s
    if isinstance(v, int | str):
        return str(v)
    return json.dumps(v, separators=(",", ":"), default=str)


def _safe(s: str) -> str:
    out = "".join(c if (c.isalnum() or c in "._=,+-") else "_" for c in s)
    return out.strip(".") or "_"


def variant_label(overrides: Mapping) -> str:
    """'theta0=30' for {"theta0": 30.0}; 'a=1,b=x' for two keys; 'default' for {}. Filesystem-safe."""
    if LABEL_KEY in overrides:
        return _safe(str(overrides[LABEL_KEY]))
    if not overrides:
        return DEFAULT_LABEL
    return _safe(",".join(f"{k}={_format_value(v)}" for k, v in overrides.items()))


def split_variant(variant: Mapping) -> tuple[str, dict]:
    """(label, Params overrides) of one VARIANTS entry."""
    label = variant_label(variant)
    return label, {k: v for k, v in variant.items() if k != LABEL_KEY}


def param_fields(params_cls) -> list[str]:
    return [f.name for f in dataclasses.fields(params_cls)]


def _coerce(params_cls, key: str, value):
    """JSON-ish value → the field's type where unambiguous (int → float, list → tuple)."""
    default = None
    for f in dataclasses.fields(params_cls):
        if f.name == key:
            if f.default is not dataclasses.MISSING:
                default = f.default
            elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
                default = f.default_factory()  # type: ignore[misc]
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, tuple) and isinstance(value, list):
        return tuple(value)
    return value


def check_keys(params_cls, overrides: Mapping, where: str) -> None:
    valid = param_fields(params_cls)
    unknown = [k for k in overrides if k not in valid]
    if unknown:
        raise ValueError(f"unknown parameter {', '.join(map(repr, unknown))} in {where}; allowed: {valid}")


def resolve_params(module, tier: str, variant: Mapping | None = None, overrides: Mapping | None = None):
    """Params() ← TIERS[tier] ← variant ← overrides, each key checked against the Params fields."""
    if tier not in TIER_NAMES:
        raise ValueError(f"tier {tier!r} not allowed; allowed: {list(TIER_NAMES)}")
    cls = module.Params
    merged: dict = {}
    for where, layer in (
        (f"TIERS[{tier!r}]", module.TIERS.get(tier, {})),
        ("variant", variant or {}),
        ("--set", overrides or {}),
    ):
        layer = {k: v for k, v in layer.items() if not (where == "variant" and k == LABEL_KEY)}
        check_keys(cls, layer, where)
        merged.update({k: _coerce(cls, k, v) for k, v in layer.items()})
    return dataclasses.replace(cls(), **merged)


def params_to_dict(params) -> dict:
    return to_jsonable(dataclasses.asdict(params))


def to_jsonable(obj):
    """Plain JSON types from numpy scalars/arrays, tuples, Paths, dataclasses and mappings."""
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj))
    try:
        import numpy as np

        if isinstance(obj, np.ndarray):
            return to_jsonable(obj.tolist())
        if isinstance(obj, np.generic):
            return to_jsonable(obj.item())
    except ImportError:  # pragma: no cover
        pass
    if hasattr(obj, "__fspath__"):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON-serialisable: {obj!r}")


def tier_variants(module, tier: str) -> list[dict]:
    variants = getattr(module, "VARIANTS", None) or {}
    return [dict(v) for v in variants.get(tier, [{}])] or [{}]


# -- conformance -----------------------------------------------------------------------------------


def check_case(module) -> None:
    """Raise CaseError listing every way ``module`` departs from the protocol; return None if it conforms."""
    where = getattr(module, "__name__", repr(module))
    problems: list[str] = []
    missing = [a for a in _REQUIRED if not hasattr(module, a)]
    if missing:
        raise CaseError(f"case module {where} lacks {missing}; a case defines {list(_REQUIRED)}")
    if not (module.__doc__ or "").strip():
        problems.append("no module docstring (physics paragraph + reference)")
    if not isinstance(module.NAME, str) or not module.NAME or _safe(module.NAME) != module.NAME:
        problems.append(f"NAME {module.NAME!r} must be a non-empty filesystem-safe str")
    if not isinstance(module.REFERENCE, str) or not module.REFERENCE.strip():
        problems.append("REFERENCE must be a non-empty str (the citation)")
    if not isinstance(module.ASSUMPTIONS, list | tuple) or not all(
        isinstance(a, str) and a.strip() for a in module.ASSUMPTIONS
    ):
        problems.append("ASSUMPTIONS must be a list of non-empty str")
    cls = module.Params
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        problems.append("Params must be a dataclass")
        raise CaseError(f"case module {where}: " + "; ".join(problems))
    if not cls.__dataclass_params__.frozen:  # type: ignore[attr-defined]
        problems.append("Params must be frozen (@dataclass(frozen=True))")
    try:
        cls()
    except Exception as exc:  # noqa: BLE001
        problems.append(f"Params() with defaults fails: {exc}")
    if not isinstance(module.TIERS, Mapping) or sorted(module.TIERS) != sorted(TIER_NAMES):
        problems.append(f"TIERS must have exactly the keys {list(TIER_NAMES)}")
    else:
        for tier, layer in module.TIERS.items():
            try:
                check_keys(cls, layer, f"TIERS[{tier!r}]")
            except ValueError as exc:
                problems.append(str(exc))
    variants = getattr(module, "VARIANTS", None) or {}
    if not isinstance(variants, Mapping) or not set(variants) <= set(TIER_NAMES):
        problems.append(f"VARIANTS must be a dict keyed by tiers {list(TIER_NAMES)}")
    else:
        for tier, lst in variants.items():
            if not isinstance(lst, list | tuple) or not all(isinstance(v, Mapping) for v in lst):
                problems.append(f"VARIANTS[{tier!r}] must be a list of dicts")
                continue
            labels = [variant_label(v) for v in lst]
            if len(set(labels)) != len(labels):
                problems.append(f"VARIANTS[{tier!r}] labels are not unique: {labels}")
            for v in lst:
                try:
                    check_keys(cls, {k: x for k, x in v.items() if k != LABEL_KEY}, f"VARIANTS[{tier!r}]")
                except ValueError as exc:
                    problems.append(str(exc))
    for fn in ("simulate", "reference"):
        if not callable(getattr(module, fn)):
            problems.append(f"{fn} must be callable")
    if hasattr(module, "figures") and not callable(module.figures):
        problems.append("figures must be callable")
    tols = module.TOLERANCES
    if not isinstance(tols, Mapping) or not set(tols) <= set(TIER_NAMES):
        problems.append(f"TOLERANCES must be a dict keyed by tiers {list(TIER_NAMES)}")
    else:
        for tier, table in tols.items():
            if not isinstance(table, Mapping) or not all(isinstance(t, Tolerance) for t in table.values()):
                problems.append(f"TOLERANCES[{tier!r}] must map metric names to Tolerance")
    paper = getattr(module, "PAPER", None) or {}
    if not isinstance(paper, Mapping) or not all(_number(v) is not None for v in paper.values()):
        problems.append("PAPER must map metric names to numbers")
    if problems:
        raise CaseError(f"case module {where} does not follow the protocol: " + "; ".join(problems))
