"""Command line.

    python -m irl_course demo [--seed N]              the course tour
    python -m irl_course rlc score FILE               RLC scores of the use cases in FILE, with verdicts
    python -m irl_course rlc rank FILE [--all]        the use cases from least to most complex
    python -m irl_course rlc plot FILE -o fig.png     a colour-coded overview figure
    python -m irl_course rlc template                 print a JSON template to fill in
    python -m irl_course calibrate POSES.csv TRACKER.csv [-o out.json]   hand-eye calibration (chapter 09)
    python -m irl_course capstone [--method M ..] [--viapoints N ..] [--seeds K]   chapter 11's grid, or cells of it
    python -m irl_course sweep SPEC --out results.jsonl [--backend B] [--address A] [--workers N]   seed x setting sweeps
    python -m irl_course sweep-table results.jsonl --by method --metric success   mean, 95% bootstrap CI, IQM
    python -m irl_course --version

Installed, the same commands run as ``irl-course ...``; the help texts name the program as it was invoked.

FILE is a JSON file of use cases or the word ``thesis`` (the 15 use cases of thesis chapter 4).
"""

from __future__ import annotations

import argparse
import sys

RLC_HELP = """\
RLC (thesis ch. 4): score observations, actions, reward, simulation 1 (simple) to 5 (not achievable); weight each.
RLC score S = w.x / sum(w) (Eq. 4.2); its colour is S rounded: 1 green, 2 yellow, 3 orange, 4 red, 5 blue.
Any variable at 5 makes a use case not achievable: flagged, and left out of `rank` unless --all (as in Table 4.9)."""

FILE_HELP = "a JSON file of use cases (start from `rlc template`), or `thesis` for the 15 use cases of thesis chapter 4"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["capstone"]:  # its own parser (irl_course.capstone.grid.main)
        from irl_course.capstone import grid

        return grid.main(argv[1:])
    if argv[:1] == ["calibrate"]:  # its own parser (irl_course.robot.calibrate_cli) handles the rest, --help included
        from irl_course.robot import calibrate_cli

        return calibrate_cli.main(argv[1:])
    if argv[:1] in (["sweep"], ["sweep-table"]):  # irl_course.sweep parses the rest, --help included
        from irl_course import sweep

        return sweep.main(argv)
    from irl_course import __version__
    from irl_course.utils.cli import program_name

    parser = argparse.ArgumentParser(prog=program_name(), description="irl_course command line")
    parser.add_argument("--version", action="version", version=f"irl_course {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    demo = sub.add_parser("demo", help="run one quick, real result from every chapter and save figures under outputs/")
    demo.add_argument("--seed", type=int, default=0, help="the seed every chapter step starts from (default 0)")

    rlc = sub.add_parser("rlc", help="score, rank and plot RL use cases with the RLC method (chapter 08)",
                         description=RLC_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    rlc_sub = rlc.add_subparsers(dest="rlc_command", required=True)
    score = rlc_sub.add_parser("score", help="print the RLC score, colour and verdict of each use case in FILE",
                               description=RLC_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    score.add_argument("file", metavar="FILE", help=FILE_HELP)
    score.add_argument("--sensitivity", action="store_true", help="also print dS/dw, how S moves per unit of each weight")
    ranking = rlc_sub.add_parser("rank", help="rank the use cases in FILE from least to most complex",
                                 description=RLC_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    ranking.add_argument("file", metavar="FILE", help=FILE_HELP)
    ranking.add_argument("--all", action="store_true", help="keep not-achievable use cases in the ranking (as Table 4.9 does)")
    plot = rlc_sub.add_parser("plot", help="save a colour-coded overview of the use cases in FILE",
                              description=RLC_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    plot.add_argument("file", metavar="FILE", help=FILE_HELP)
    plot.add_argument("-o", "--output", required=True, help="where to save the figure (e.g. fig.png)")
    plot.add_argument("--ranked", action="store_true", help="order the rows by RLC score (all use cases kept)")
    rlc_sub.add_parser("template", help="print a JSON template to copy and fill in for your own use case")

    calibrate = sub.add_parser("calibrate", add_help=False,
                               help="hand-eye calibration from POSES.csv and TRACKER.csv (chapter 09; see calibrate --help)")
    calibrate.add_argument("arguments", nargs=argparse.REMAINDER)
    sub.add_parser("sweep", add_help=False, help="run a grid of trials (settings x seeds), resumable (see sweep --help)")
    sub.add_parser("sweep-table", add_help=False,
                   help="mean, 95%% bootstrap CI and IQM of a sweep's metric by group (see sweep-table --help)")
    sub.add_parser("capstone", add_help=False,
                   help="chapter 11: run cells of the meat-hook grid (method x viapoints x seed), print the table")

    args = parser.parse_args(argv)
    if args.command == "demo":
        from irl_course import demo as tour

        tour.run(seed=args.seed)
        return 0
    return _rlc(args)


def _rlc(args) -> int:
    from irl_course.robot import rlc

    for stream in (sys.stdout, sys.stderr):  # a terminal that cannot show a character gets an escape, not a crash
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    if args.rlc_command == "template":
        sys.stdout.write(rlc.template_text())
        return 0
    try:
        if args.rlc_command == "plot":
            _check_figure_path(args.output, args.file)
        cases = rlc.load_use_cases(args.file)
    except rlc.RLCError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    colour = sys.stdout.isatty()
    if args.rlc_command == "score":
        print(rlc.format_table(cases, colour=colour))
        if args.sensitivity:
            print("\ndS/dw (change of S per +1 of one weight; >0 pushes S up):")
            for case in cases:
                slopes = rlc.weight_sensitivity(case)
                print(f"  {case.name}: " + "  ".join(f"{v} {d:+.3f}" for v, d in slopes.items()))
        blocked = [c for c in cases if not c.achievable]
        n_ok = len(cases) - len(blocked)
        print(f"\n{n_ok} of {len(cases)} use case(s) achievable."
              + (" Not achievable: " + "; ".join(f"{c.name} ({', '.join(c.blockers)} = 5)" for c in blocked) if blocked else ""))
    elif args.rlc_command == "rank":
        ranked = rlc.rank(cases, include_not_achievable=args.all)
        kept = {id(c) for c in ranked}                     # by identity: `c not in ranked` is quadratic
        left_out = [c for c in cases if id(c) not in kept]
        if ranked:
            print(rlc.format_table(ranked, colour=colour, ranked=True))
        else:
            print("no achievable use case to rank")
        if left_out:
            print("\nleft out (a variable at 5, not achievable; --all keeps them): "
                  + ", ".join(f"{c.name} (S = {c.score:.3f})" for c in left_out))
    elif args.rlc_command == "plot":
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from irl_course.utils import plotting

        plotting.use_style()
        shown = rlc.rank(cases, include_not_achievable=True) if args.ranked else cases
        fig = rlc.plot_overview(shown, title=f"RLC overview of {args.file}")
        from pathlib import Path

        from irl_course.utils.atomic import atomic_write

        try:
            with atomic_write(args.output) as f:       # an interrupted save keeps the old figure
                fig.savefig(f, format=Path(args.output).suffix[1:].lower())
        except OSError as exc:
            print(f"error: cannot save {args.output}: {exc.strerror or exc}", file=sys.stderr)
            return 2
        plt.close(fig)
        print(f"saved {args.output} ({len(shown)} use case(s))")
    return 0


def _check_figure_path(output: str, source: str) -> None:
    """Refuse, before any work, a figure path without a known extension, in a missing folder, or = the input."""
    from pathlib import Path

    from irl_course.robot.rlc import RLCError
    from irl_course.utils.atomic import check_not_an_input

    path = Path(output)
    formats = ("png", "pdf", "svg", "jpg", "jpeg", "eps", "ps", "tif", "tiff", "webp")
    if path.suffix[1:].lower() not in formats:
        raise RLCError(f"-o {output}: give a file name ending in one of {', '.join('.' + f for f in formats)} "
                       "(the extension picks the format)")
    if not path.parent.is_dir():
        raise RLCError(f"-o {output}: the folder {str(path.parent)!r} does not exist")
    try:
        check_not_an_input(path, None if source == "thesis" else source)
    except ValueError as exc:
        raise RLCError(f"-o {output}: {exc}") from None


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:  # e.g. `python -m irl_course rlc rank thesis | head`
        sys.stderr.close()
        sys.exit(0)
