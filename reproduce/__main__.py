"""Rerun every validation case at a tier, reusing fresh results, then build the report.

    python -m reproduce --tier ci --arch cpu --jobs 2 [--precision f64] [--force] [--timeout S]

Cases whose ``results/<case>/<tier>.json`` matches the parameter hash are not rerun (``--force``
reruns them). A case module that fails to import is listed in the report (``results/_sections/``).
The report is built in every case; the exit status is then 0 if every metric with a tolerance passed,
1 if any failed (or a case could not run), 2 for bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from validation import protocol, runtime
from validation.atomic import atomic_write_json
from validation.cli import summary_lines
from validation.runner import available_cases, default_results_dir, execute, plan

BROKEN_SECTION = "broken_cases.json"


def _record_broken(results_dir: Path, errors: dict) -> None:
    path = results_dir / "_sections" / BROKEN_SECTION
    if not errors:
        path.unlink(missing_ok=True)
        return
    atomic_write_json(
        path,
        {
            "title": "Case modules that failed to import",
            "text": "These validation modules raised on import and were not run; their metrics are missing.",
            "table": {
                "columns": ["module", "error"],
                "rows": [[ref, f"{type(exc).__name__}: {exc}"] for ref, exc in errors.items()],
            },
        },
    )


def _profile_table(results_dir: Path, force: bool) -> None:
    """The pairwise-profile comparison (tools/compare_profiles.py), a report section of its own;
    rerun only when missing or with --force (it takes ~10 min on 2 cores)."""
    import subprocess

    out = results_dir / "_sections" / "profiles.json"
    if out.exists() and not force:
        return
    tool = Path(__file__).resolve().parents[1] / "tools" / "compare_profiles.py"
    subprocess.run([sys.executable, str(tool), "--out", str(out)], check=False)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m reproduce", description=__doc__.split("\n\n")[0])
    ap.add_argument("--tier", default="ci")
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--precision", default="f64")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--results-dir", default=None, help="results folder (default: ./results)")
    ap.add_argument("--out", default=None, help="report folder (default: reports/_build)")
    ap.add_argument("--force", action="store_true", help="rerun fresh cases too")
    ap.add_argument("--timeout", type=float, default=None, help="seconds per run before it is failed")
    args = ap.parse_args(argv)
    results_dir = Path(args.results_dir) if args.results_dir else default_results_dir()
    errors: dict = {}
    try:
        if args.tier not in protocol.TIER_NAMES:
            raise ValueError(f"--tier {args.tier!r} not allowed; allowed: {', '.join(protocol.TIER_NAMES)}")
        runtime.check(args.arch, args.precision)
        if args.jobs < 1:
            raise ValueError(f"--jobs {args.jobs!r} not allowed; allowed: an integer >= 1")
        cases = available_cases(errors=errors)
        runs = plan(sorted(cases), args.tier, {}) if cases else []
    except ValueError as exc:
        print(f"python -m reproduce: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    for ref, exc in errors.items():
        print(f"warning: case module {ref} failed to import: {type(exc).__name__}: {exc}", file=sys.stderr)
    _record_broken(results_dir, errors)
    outcomes = (
        execute(
            runs,
            args.jobs,
            args.arch,
            args.precision,
            results_dir=results_dir,
            skip_fresh=not args.force,
            timeout_s=args.timeout,
        )
        if runs
        else []
    )
    if outcomes:
        print("\n".join(summary_lines(outcomes)))
    else:
        print("no validation cases found", file=sys.stderr)
    _profile_table(results_dir, args.force)
    from reports import build

    html_path, pdf_path = build(results_dir, args.out)
    print(f"wrote {html_path}\nwrote {pdf_path}")
    return 0 if all(o.passed for o in outcomes) and not errors else 1


if __name__ == "__main__":
    sys.exit(main())
