"""Command line: ``taichi-isph [--arch cpu|gpu] [--precision f32|f64] COMMAND``.

Bad input prints one line naming the value and the allowed range, and exits with code 2.
"""

import argparse
import sys


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse's own convention)
        print(f"taichi-isph: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _cmd_info(args) -> int:
    import numpy
    import taichi as ti

    from . import __version__

    print(f"taichi-isph {__version__}; taichi {'.'.join(map(str, ti.__version__))}; numpy {numpy.__version__}")
    print(f"arch={args.arch} precision={args.precision}")
    return 0


def _cmd_resume(args) -> int:
    from .simulation import Simulation

    sim = Simulation.from_checkpoint(args.checkpoint)
    sim.run(args.t_end, output_dir=args.output, frame_every=args.frame_every,
            checkpoint_every=args.checkpoint_every)
    print(f"t={sim.t:.6e} s after {sim.steps} steps; last dt limit: {sim.timestep.binding}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="taichi-isph", description=__doc__.splitlines()[0])
    p.add_argument("--arch", default="cpu", choices=["cpu", "gpu"], help="Taichi backend (default cpu)")
    p.add_argument("--precision", default="f64", choices=["f32", "f64"], help="floating point (default f64)")
    p.add_argument("--threads", type=int, default=None, help="CPU threads (default: all cores)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sub.add_parser("info", help="versions and backend").set_defaults(func=_cmd_info)
    r = sub.add_parser("resume", help="continue a run from its checkpoint.npz")
    r.add_argument("checkpoint")
    r.add_argument("--t-end", type=float, required=True, help="end time [s]")
    r.add_argument("--output", default="output", help="folder for VTU frames and checkpoints")
    r.add_argument("--frame-every", type=float, default=None, help="VTU frame interval [s]")
    r.add_argument("--checkpoint-every", type=float, default=None, help="checkpoint interval [s]")
    r.set_defaults(func=_cmd_resume)
    try:
        from validation.cli import add_validate_parser, run_validate
    except ImportError:  # the engine works without the validation suite
        pass
    else:
        add_validate_parser(sub)
        sub.choices["validate"].set_defaults(func=run_validate, needs_init=False)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if getattr(args, "needs_init", True):
            from .runtime import init

            init(args.arch, args.precision, args.threads)
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, KeyError) as err:
        print(f"taichi-isph: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
