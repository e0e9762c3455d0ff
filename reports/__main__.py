"""``python -m reports [--results-dir results] [--out reports/_build]``: build the HTML and PDF report."""

import argparse
import sys

from .builder import build


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m reports", description=__doc__)
    ap.add_argument("--results-dir", default=None, help="results folder (default: ./results)")
    ap.add_argument("--out", default=None, help="output folder (default: reports/_build)")
    args = ap.parse_args(argv)
    html_path, pdf_path = build(args.results_dir, args.out)
    print(f"wrote {html_path}\nwrote {pdf_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
