"""The ``interlaced`` command: the seed paper's simulation section.

``interlaced [--out DIR] [--estimates {half,nominal}] [--setpoints V ...]
[--hold S] [--format {png,pdf,svg}]`` simulates the paper-style scenario
with the adaptive loop, the same loop with an ideal current and the PID
baseline (`systems.paper.run_paper_scenario`), writes the eight figures
of `systems.figures` and the responses as CSV files, and prints a table
of tracking metrics.  The output folder is checked before any simulation.
"""

import argparse
import os
import pathlib
import sys
import tempfile
from importlib.metadata import PackageNotFoundError, version

from .paper import (
    ESTIMATE_CHOICES,
    metrics_table,
    run_paper_scenario,
    write_response_csv,
)
from .scenarios import PAPER_HOLD, PAPER_SETPOINTS, setpoint_steps
from .simulation import DEFAULT_TOLERANCES

__all__ = ['main', 'FORMATS', 'csv_files']

#: Figure file formats of ``--format``.
FORMATS = ('png', 'pdf', 'svg')


def csv_files(runs):
    """File stem -> response, for the CSV files of a `PaperRuns`."""
    return {'adaptive': runs.adaptive, 'pid': runs.pid,
            'adaptive_ideal_current': runs.adaptive_ideal,
            'adaptive_step_detail': runs.step_detail.response}


def _version():
    try:
        return version('interlaced')
    except PackageNotFoundError:
        return 'unknown (not installed: pip install -e .)'


def _positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0 or value == float('inf'):
        raise argparse.ArgumentTypeError(f"must be positive and finite, "
                                         f"got {text}")
    return value


def _finite_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value != value or abs(value) == float('inf'):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def _parser():
    parser = argparse.ArgumentParser(
        prog='interlaced',
        description=(
            "Reproduce the simulation section of the seed paper: the "
            "observer-based adaptive controller (interlaced design) of a "
            "DC-motor-driven single-link arm, next to a PID baseline, on "
            "the nominal plant and gains. Writes eight figures (1 "
            "tracking, 2 tracking error, 3 armature current and current "
            "error, 4 motor voltage with the largest set-point step "
            "resolved every 0.1 ms, 5 observer error eps2, 6 parameter "
            "estimates, 7 adaptive vs PID, 8 Lyapunov function V2 with and "
            "without an ideal current loop), the responses as CSV files "
            "(one column per signal), and prints a table of tracking "
            "metrics for both loops."))
    parser.add_argument('--version', action='version',
                        version=f'%(prog)s {_version()}')
    parser.add_argument(
        '--out', metavar='DIR', type=pathlib.Path,
        default=pathlib.Path('figures'),
        help="folder for the figures and CSV files, created if missing "
             "(default: figures)")
    parser.add_argument(
        '--estimates', choices=ESTIMATE_CHOICES, default='half',
        help="initial parameter estimates of the adaptive law: 'half' "
             "starts a1, a2, b0 at half their true values (default), "
             "'nominal' at the true values; p = 1/b0 of the estimate")
    parser.add_argument(
        '--setpoints', metavar='RAD', type=_finite_float, nargs='+',
        default=list(PAPER_SETPOINTS),
        help="desired angles [rad], in order (default: "
             + ' '.join(f'{v:g}' for v in PAPER_SETPOINTS) + ")")
    parser.add_argument(
        '--hold', metavar='S', type=_positive_float, default=PAPER_HOLD,
        help=f"time at each set-point [s], a multiple of 5 ms (default: "
             f"{PAPER_HOLD:g})")
    parser.add_argument(
        '--format', choices=FORMATS, default='png',
        help="file format of the figures: PNG (default), PDF or SVG")
    return parser


def _unusable_folder(out):
    """Why `out` cannot take the files, or None if it can."""
    if out.exists() and not out.is_dir():
        return f"--out {out}: is a file, not a folder"
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as error:
        return (f"--out {out}: cannot write there "
                f"({error.strerror or error})")
    if not os.access(out, os.W_OK):
        return f"--out {out}: cannot write there (permission denied)"
    return None


def main(argv=None):
    """Run the ``interlaced`` command.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success; 2 for an output folder that cannot be written
        (said in one line on standard error, before any simulation).
        argparse exits with 2 on a bad option.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        setpoint_steps(args.setpoints, args.hold)
    except ValueError as error:
        parser.error(str(error))
    problem = _unusable_folder(args.out)
    if problem is not None:
        print(f"interlaced: error: {problem}", file=sys.stderr)
        return 2
    # Headless: select Agg before any figure exists.
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from .figures import paper_figures

    tolerances = ', '.join(f'{k} {v:g}' for k, v in DEFAULT_TOLERANCES.items())
    print(f"Simulating set-points "
          f"{', '.join(f'{v:g}' for v in args.setpoints)} rad, "
          f"{args.hold:g} s each, initial estimates '{args.estimates}' "
          f"({tolerances}):", flush=True)
    runs = run_paper_scenario(
        args.estimates, setpoints=args.setpoints, hold=args.hold,
        progress=lambda text: print(text, end='', flush=True))

    written = []
    for stem, fig in paper_figures(**runs._asdict()).items():
        path = args.out / f'{stem}.{args.format}'
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    for stem, resp in csv_files(runs).items():
        path = args.out / f'{stem}.csv'
        write_response_csv(resp, path)
        written.append(path)

    print()
    print(metrics_table({'adaptive': runs.adaptive, 'PID': runs.pid}))
    print()
    print(f"Wrote {len(written)} files to {args.out.resolve()}:")
    for path in written:
        print(f"  {path}")
    return 0
