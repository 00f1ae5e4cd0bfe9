"""Command line: ``python -m irl_course demo [--seed N]`` runs the course tour."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m irl_course", description="irl_course command line")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="run one quick, real result from every chapter and save figures under outputs/")
    demo.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.command == "demo":
        from irl_course import demo as tour

        tour.run(seed=args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
