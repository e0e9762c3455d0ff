"""Execute one serialised ``Run`` in this process (the unit a cluster scheduler launches).

    python -m validation.run_one '<run json>' [--arch cpu|gpu] [--precision f32|f64] [--results-dir DIR]
    python -m validation.run_one run.json ...        # a file holding the run's JSON; "-" reads stdin

Writes ``<results-dir>/<case>/<tier>/<label>/run_result.json``; exit 0 if the run completed, 1 if it
raised (recorded in that file), 2 for bad input. When all runs of a case are done, the sweep calls
``validation.runner.collect(runs, arch=..., precision=..., results_dir=...)`` to write the case's
``<tier>.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import runtime
from .runner import Run, default_results_dir, execute_one


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.run_one", description=__doc__.splitlines()[0])
    ap.add_argument("run", help="the Run as JSON text, a path to a JSON file, or '-' for stdin")
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--precision", default="f64")
    ap.add_argument("--results-dir", default=None)
    ap.add_argument("--threads", type=int, default=None, help="CPU threads for Taichi (default: all)")
    args = ap.parse_args(argv)
    try:
        runtime.check(args.arch, args.precision)
        text = args.run
        if text == "-":
            text = sys.stdin.read()
        elif not text.lstrip().startswith("{"):
            text = Path(text).read_text()
        run = Run.from_json(text)
        run.params()  # bad case / params → exit 2 before anything runs
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    results_dir = Path(args.results_dir) if args.results_dir else default_results_dir()
    run.outdir(results_dir).mkdir(parents=True, exist_ok=True)
    res = execute_one(run, args.arch, args.precision, results_dir.resolve(), args.threads)
    if not res["ok"]:
        print(f"{run.key}: {res['error_message']}", file=sys.stderr)
    return 0 if res["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
