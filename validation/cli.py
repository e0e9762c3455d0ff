"""``taichi-isph validate``: run validation cases at a tier and judge them against their tolerances.

    taichi-isph validate [CASE ...] --tier smoke|ci|paper --arch cpu|gpu --precision f32|f64 --jobs N
                         [--set KEY=VALUE ...] [--sweep KEY=V1,V2,... ...] [--emit-plan FILE]
                         [--results-dir DIR] [--skip-fresh] [--timeout S]
    taichi-isph validate --list          (or: taichi-isph validate list)

No CASE: every case. ``--set`` values are parsed as JSON when possible (``dx=1e-5``, ``flag=true``,
``g=[0,-9.81]``), else taken as strings. ``--sweep`` runs every variant at each value of a key (several
``--sweep``: the Cartesian product), e.g. ``contact_angle --set profile=smooth --sweep theta0=30,45,60
--sweep mu=0.01,0.02``; ``--emit-plan FILE`` writes those runs as JSON lines for a cluster job array
instead of running them (``python -m validation.run_one`` per line, then ``python -m validation.collect
FILE``). Exit status: 0 every metric with a tolerance passes, 1 some
fail (or a run crashed), 2 bad input (one line on stderr naming the bad value and the allowed ones).

The engine's ``taichi_isph/cli.py`` wires it in with::

    from validation.cli import add_validate_parser      # lazily, inside its main()
    add_validate_parser(subparsers)                     # sets args.func = run_validate
    ...
    return args.func(args)                              # or: return run_validate(args)
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping

from . import protocol, runtime
from .runner import Outcome, available_cases, execute, sweep, write_plan

PROG = "taichi-isph validate"


class BadInput(ValueError):
    """Bad command-line input: reported in one line, exit status 2."""


def _value(text: str):
    """A --set / --sweep value: JSON when it parses, else the text."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def parse_sets(items: list[str] | None) -> dict:
    """["dx=1e-5", "profile=smooth"] → {"dx": 1e-05, "profile": "smooth"} (JSON when it parses)."""
    out: dict = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise BadInput(f"--set {item!r} not allowed; allowed: KEY=VALUE")
        out[key.strip()] = _value(text)
    return out


def parse_sweeps(items: list[str] | None) -> dict:
    """["theta0=30,45,60", "mu=[0.01, 0.02]"] → {"theta0": [30, 45, 60], "mu": [0.01, 0.02]}: a JSON list,
    or comma-separated values (each JSON when it parses)."""
    out: dict = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or not text.strip():
            raise BadInput(f"--sweep {item!r} not allowed; allowed: KEY=V1,V2,... or KEY=[V1, V2, ...]")
        if key in out:
            raise BadInput(f"--sweep {key!r} given twice; allowed: each key once")
        try:
            values = json.loads(text)
        except ValueError:
            values = None
        if not isinstance(values, list):
            values = [_value(v.strip()) for v in text.split(",") if v.strip()]
        out[key] = values
    return out


def add_validate_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    # tier/arch/precision/jobs are checked in run_validate (not argparse choices) for one-line errors
    p.add_argument("cases", nargs="*", metavar="CASE", help="case names (default: all); 'list' lists them")
    p.add_argument("--tier", default="ci", help=f"one of {', '.join(protocol.TIER_NAMES)} (default: ci)")
    # SUPPRESS: a value given to the engine's top-level parser (taichi-isph --arch gpu validate) survives
    p.add_argument(
        "--arch", default=argparse.SUPPRESS, help=f"one of {', '.join(runtime.ARCHES)} (default: cpu)"
    )
    p.add_argument(
        "--precision",
        default=argparse.SUPPRESS,
        help=f"one of {', '.join(runtime.PRECISIONS)} (default: f64)",
    )
    p.add_argument(
        "--threads", default=argparse.SUPPRESS, help="CPU threads per worker (default: cores // jobs)"
    )
    p.add_argument("--jobs", default="1", help="worker processes at once (default: 1)")
    p.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a Params field of every run (repeatable)",
    )
    p.add_argument(
        "--sweep",
        dest="sweeps",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="run every variant at each value (repeatable: the Cartesian product); labels gain KEY=value",
    )
    p.add_argument(
        "--emit-plan",
        default=None,
        metavar="FILE",
        help="write the runs to FILE, one JSON line each, and run nothing (a cluster job array: "
        "python -m validation.run_one per line, then python -m validation.collect FILE)",
    )
    p.add_argument("--results-dir", default=None, help="results folder (default: ./results)")
    p.add_argument(
        "--skip-fresh", action="store_true", help="skip cases whose results file matches the parameter hash"
    )
    p.add_argument("--timeout", default=None, help="seconds per run before it is killed and failed")
    p.add_argument("--list", action="store_true", help="list the available cases and exit")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    return p


def add_validate_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``validate`` sub-command to an ``argparse`` subparsers object; sets ``func=run_validate``."""
    p = subparsers.add_parser(
        "validate", help="run validation cases and judge them", description=__doc__.split("\n\n")[0]
    )
    add_validate_arguments(p)
    p.set_defaults(func=run_validate)
    return p


def _positive_int(name: str, text) -> int:
    try:
        value = int(text)
    except (TypeError, ValueError):
        value = 0
    if value < 1:
        raise BadInput(f"{name} {text!r} not allowed; allowed: an integer >= 1")
    return value


def _timeout(text) -> float | None:
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (value > 0 and math.isfinite(value)):
        raise BadInput(f"--timeout {text!r} not allowed; allowed: seconds > 0")
    return value


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return "-" if x is None else str(x)


def summary_lines(outcomes: list[Outcome]) -> list[str]:
    rows = [("case/tier", "metric", "measured", "expected", "error", "tolerance", "result")]
    for o in outcomes:
        for name, m in o.data.get("metrics", {}).items():
            tol = m.get("tolerance")
            tol_s = protocol.Tolerance.from_dict(tol).describe() + f" {tol['kind']}" if tol else "-"
            res = {True: "pass", False: "FAIL", None: "report"}[m.get("pass")]
            rows.append(
                (
                    f"{o.case}/{o.tier}",
                    name,
                    _fmt(m.get("measured")),
                    _fmt(m.get("expected")),
                    _fmt(m.get("error")),
                    tol_s,
                    res,
                )
            )
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    for o in outcomes:
        for v in o.data.get("variants", []):
            if not v.get("ok", True):
                first = (v.get("error_message") or "").splitlines()[:1]
                lines.append(f"run failed: {o.case}/{o.tier}/{v.get('label')}: {''.join(first)}")
    return lines


def list_lines(cases: Mapping[str, str]) -> list[str]:
    from . import registry

    lines = []
    for name in sorted(cases):
        module = registry.load(cases[name])
        ref = " ".join(str(getattr(module, "REFERENCE", "")).split())
        lines.append(f"{name:24s} {ref}")
    return lines


def run_validate(args: argparse.Namespace) -> int:
    """Execute ``validate`` from parsed arguments; returns the exit status (0 pass, 1 fail, 2 bad input)."""
    errors: dict = {}
    try:
        cases = list(args.cases)
        found = available_cases(errors=errors)
        if args.list or (cases == ["list"] and "list" not in found):
            print("\n".join(list_lines(found)) or "no validation cases found")
            for ref, exc in errors.items():
                print(
                    f"warning: case module {ref} failed to import: {type(exc).__name__}: {exc}",
                    file=sys.stderr,
                )
            return 0
        if args.tier not in protocol.TIER_NAMES:
            raise BadInput(f"--tier {args.tier!r} not allowed; allowed: {', '.join(protocol.TIER_NAMES)}")
        arch, precision = getattr(args, "arch", "cpu"), getattr(args, "precision", "f64")
        runtime.check(arch, precision)
        jobs = _positive_int("--jobs", args.jobs)
        threads = getattr(args, "threads", None)
        threads = None if threads is None else _positive_int("--threads", threads)
        timeout = _timeout(args.timeout)
        sets = parse_sets(args.sets)
        unknown = [c for c in cases if c not in found]
        if unknown:
            broken = "; ".join(f"{r} failed to import ({type(e).__name__}: {e})" for r, e in errors.items())
            raise BadInput(
                f"unknown case {', '.join(map(repr, unknown))}; allowed: {', '.join(sorted(found))}"
                + (f" ({broken})" if broken else "")
            )
        runs = sweep(cases, args.tier, sets, parse_sweeps(getattr(args, "sweeps", [])))
    except ValueError as exc:  # BadInput, unknown Params field, Params validation, CaseError
        print(f"{PROG}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    for ref, exc in errors.items():
        print(f"warning: case module {ref} failed to import: {type(exc).__name__}: {exc}", file=sys.stderr)
    if not runs:
        print("no validation cases found", file=sys.stderr)
        return 1 if errors else 0
    if getattr(args, "emit_plan", None):
        try:
            count = write_plan(runs, args.emit_plan)
        except OSError as exc:
            print(f"{PROG}: error: --emit-plan {args.emit_plan!r}: {exc.strerror or exc}", file=sys.stderr)
            return 2
        opts = f"--arch {arch} --precision {precision}" + (
            f" --results-dir {args.results_dir}" if args.results_dir else "")
        print(f"wrote {count} runs to {args.emit_plan}; run line K with: sed -n Kp {args.emit_plan} | "
              f"python -m validation.run_one - {opts}; then: python -m validation.collect {args.emit_plan} {opts}")
        return 0
    outcomes = execute(
        runs,
        jobs,
        arch,
        precision,
        results_dir=args.results_dir,
        skip_fresh=args.skip_fresh,
        timeout_s=timeout,
        threads=threads,
        log=None if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True)),
    )
    print("\n".join(summary_lines(outcomes)))
    ok = all(o.passed for o in outcomes) and not (errors and not cases)
    return 0 if ok else 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m validation", description=__doc__.split("\n\n")[0])
    return add_validate_arguments(p)


def main(argv: list[str] | None = None) -> int:
    return run_validate(build_parser().parse_args(argv))
