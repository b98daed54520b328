"""``omnimav simulate SCENARIO``: run one of the paper's scenarios through the FMUs.

Examples::

    omnimav simulate sim1                       # Sim 1 on dist/ClosedLoopNative.ssp, results in results/
    omnimav simulate sim1 --ssp dist/ClosedLoop.ssp   # the same on the PythonFMU FMUs
    omnimav simulate circle --step 0.005 --method jacobi
    omnimav simulate sim1 --set plant.m_b=5.2 --set controller.pole[1]=-0.8
    omnimav simulate circle-attitude --ssp dist/ClosedLoopServo.ssp --out /tmp/servo
    omnimav simulate sim1 --set reference.phi_target=2.0   # through phi = 90 deg: stops, singular

A run stops where the controller flags a singular configuration (cos(theta_1) or u_Ns through 0),
keeps the rows so far and exits with status 1 (--through-singular: keep going).

The CSV is complete when the command exits; the figures are drawn by a detached process and
appear a second or two later (harness/report/background_plots.py: the next run of the same
scenario into the same folder waits for them, and wait_for_figures(OUT, SCENARIO) does).
"""
from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import replace
from pathlib import Path

from omnimav_fmu import names

from ..cosim.options import LOOPS, METHODS, RunOptions
from ..systems.scenarios import SCENARIO_NAMES, TRACKING

# FMPy, lxml and the master are imported by run, after the arguments are parsed

#: The SSP run when --ssp is not given: the native FMUs (the PythonFMU FMUs' C twins: same
#: variables, same results to ~1e-12, about 7x faster; dist/ClosedLoop.ssp runs the PythonFMU ones).
DEFAULT_SSP = Path(__file__).resolve().parents[2] / "dist" / "ClosedLoopNative.ssp"

#: The run stops (exit status 1) when this output is true: the controller's singular flag.
STOP_WHEN = names.qualified(names.CONTROLLER, "singular")

#: Runs with at least this many steps show a progress bar (on a terminal).
PROGRESS_MIN_STEPS = 5000


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``simulate`` (with :func:`run` as its ``func``)."""
    p = subparsers.add_parser(
        "simulate",
        help="run one of the paper's scenarios through the FMUs",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", choices=SCENARIO_NAMES, help="which scenario (DESIGN.md section 7)")
    p.add_argument("--step", type=float, default=None, help="communication step h [s] (default: the SSP's, else 1e-3)")
    p.add_argument("--stop", type=float, default=None, help="stop time [s] (default: the scenario's)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory (default: results/)")
    p.add_argument("--method", choices=METHODS, default="gauss-seidel", help="master algorithm (default: gauss-seidel)")
    p.add_argument("--loop", choices=LOOPS, default="auto",
                   help="who steps the FMUs: compiled (a C loop), python (the Python loop, the oracle: the same "
                        "results bit for bit), auto (compiled where a C compiler works; default)")
    p.add_argument("--set", dest="assignments", action="append", default=[], metavar="COMPONENT.NAME=VALUE",
                   help="set a parameter or start value, e.g. plant.m_b=5.2 (repeatable)")
    p.add_argument("--ssp", type=Path, default=None, help=f"SSP file to run (default: {DEFAULT_SSP.relative_to(DEFAULT_SSP.parents[1])})")
    p.add_argument("--output-interval", type=float, default=None, help="recording interval [s] (default: every step)")
    p.add_argument("--no-plots", action="store_true", help="write the CSV only")
    p.add_argument("--connections", action="store_true", help="print the connection table and exchange order first")
    p.add_argument("--quiet", action="store_true", help="no progress bar (there is none unless stderr is a terminal)")
    p.add_argument("--strict", action="store_true",
                   help="refuse to run when an input of the SSP is connected to nothing and given no value "
                        "(default: a warning naming it)")
    p.add_argument("--through-singular", action="store_true",
                   help="do not stop when the controller flags a singular configuration (default: stop there, "
                        "write the rows so far and exit with status 1)")
    p.set_defaults(func=run)
    return p


def _error(message: str) -> int:
    print(f"omnimav simulate: error: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    """Run the scenario; 0 on success, 1 if the run failed, 2 for bad arguments."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    from ..cosim.connections import ConnectionError
    from ..cosim.master import PreparedSystem, load_system, run_prepared
    from ..cosim.ordering import AlgebraicLoopError
    from ..cosim.parameters import ParameterError, parse_assignment
    from ..systems.scenarios import get_scenario
    from ..cosim.ssp import SspError
    from ..report.summary import format_summary, summarize

    ssp = args.ssp if args.ssp is not None else DEFAULT_SSP
    try:
        overrides = dict(parse_assignment(a) for a in args.assignments)
    except ParameterError as exc:
        return _error(str(exc))
    try:
        system = load_system(ssp)
    except FileNotFoundError as exc:
        hint = " (run ./build.sh to build the FMUs and SSP files)" if args.ssp is None else ""
        return _error(f"{exc}{hint}")
    except SspError as exc:
        return _error(str(exc))
    scenario = get_scenario(args.scenario)
    parameter_set = args.scenario if args.scenario in system.parameter_sets else None
    if parameter_set is None and args.scenario != "sim1":
        return _error(f"{ssp.name} has no parameter set {args.scenario!r} (has: {', '.join(system.parameter_sets) or 'none'})")
    step = args.step if args.step is not None else system.default_experiment.get("step", 1e-3)
    stop = args.stop if args.stop is not None else scenario.stop_time
    out_dir: Path = args.out
    csv_path = out_dir / f"{args.scenario}.csv"
    if out_dir.exists() and not out_dir.is_dir():
        return _error(f"--out {out_dir} is a file, not a folder")
    try:
        stop_when = (STOP_WHEN,) if not args.through_singular and STOP_WHEN.split(".")[0] in system.components else ()
        options = RunOptions(stop_time=stop, step_size=step, method=args.method, loop=args.loop,
                             parameter_set=parameter_set,
                             parameters=overrides, output_interval=args.output_interval, stop_when=stop_when)
        # a bar only on a terminal: in a log its last state would run into the summary
        progress = not args.quiet and sys.stderr.isatty() and options.n_steps >= PROGRESS_MIN_STEPS
        options = replace(options, progress=progress)
        prepared = PreparedSystem(system, options)
    except (ValueError, KeyError, ConnectionError, ParameterError, AlgebraicLoopError) as exc:
        return _error(exc.args[0] if exc.args else str(exc))
    for name in prepared.open_inputs():
        if args.strict:
            return _error(f"input {name} is connected to nothing and given no value (--strict)")
        print(f"omnimav simulate: warning: input {name} is connected to nothing and given no value: it stays at "
              f"the FMU's start value", file=sys.stderr)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)  # before the run, not after it
    except OSError as exc:
        return _error(f"--out {out_dir}: cannot create the folder ({exc.strerror})")
    if args.connections:
        print(prepared.describe(), end="\n\n")
    print(f"{scenario.description}\n  {ssp.name}, {args.method}, h = {step:g} s, stop = {stop:g} s")
    result = run_prepared(prepared)
    result.to_csv(csv_path)
    summary = format_summary(summarize(result))
    figures: list[Path] = []
    if not args.no_plots and len(result.time) > 1:  # forked last: the parent touches little memory after
        from ..report.background_plots import draw_detached, figure_files, run_figures

        tracking = args.scenario in TRACKING
        figures = figure_files(out_dir, args.scenario, tracking)
        drawer = draw_detached(run_figures(result, args.scenario, tracking, title=args.scenario), out_dir,
                               args.scenario)
    print(summary)
    print(f"  results: {csv_path}")
    if figures:
        print(f"  figures, drawn by process {drawer} in the background (ready in a few seconds):"
              if drawer is not None else "  figures:")
        for path in figures:
            print(f"  figure:  {path}")
    print(f"  animate: .venv/bin/omnimav animate {csv_path}   (a GIF of the run)")
    if not result.ok:
        print(f"omnimav simulate: run failed: {result.message}", file=sys.stderr)
        return 1
    return 0
