"""Judge the runs of a plan file once they have run (the last step of a cluster sweep).

    python -m validation.collect PLAN [--arch cpu|gpu] [--precision f32|f64] [--results-dir DIR] [--status]

PLAN is the file that ``taichi-isph validate ... --emit-plan PLAN`` wrote (one ``Run`` JSON per line);
each line was run by ``python -m validation.run_one``. Writes ``<results-dir>/<case>/<tier>.json`` per
case and prints the summary table. A run without a ``run_result.json`` (not run, or killed) counts as
failed. Exit status: 0 every metric with a tolerance passes, 1 some fail, 2 bad input. ``--status`` only prints
where each run stands (done, resumable at which simulated time, or not started) and exits 0.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import runtime
from .cli import summary_lines
from .runner import Outcome, collect, default_results_dir, group_runs, read_plan, results_path, run_status


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.collect", description=__doc__.splitlines()[0])
    ap.add_argument("plan", help="the plan file (JSON lines) written by --emit-plan")
    ap.add_argument("--arch", default="cpu", help="the arch the runs used (recorded, and part of the hash)")
    ap.add_argument("--precision", default="f64", help="the precision the runs used")
    ap.add_argument("--results-dir", default=None, help="results folder of the runs (default: ./results)")
    ap.add_argument("--status", action="store_true", help="print where each run stands, judge nothing")
    args = ap.parse_args(argv)
    try:
        runtime.check(args.arch, args.precision)
        runs = read_plan(args.plan)
        if not runs:
            raise ValueError(f"plan {args.plan!r} holds no run; allowed: a file written by --emit-plan")
        groups = group_runs(runs)  # duplicate labels: ValueError
        for r in runs:
            r.params()  # an unknown case or a bad value: bad input
    except (ValueError, OSError) as exc:
        print(f"python -m validation.collect: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    results_dir = Path(args.results_dir) if args.results_dir else default_results_dir()
    if args.status:
        print("\n".join(run_status(r, results_dir) for r in runs))
        return 0
    outcomes = []
    for (case, tier), rs in groups.items():
        data = collect(rs, arch=args.arch, precision=args.precision, results_dir=results_dir)
        outcomes.append(Outcome(case, tier, results_path(results_dir, case, tier), data))
    print("\n".join(summary_lines(outcomes)))
    return 0 if all(o.passed for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
