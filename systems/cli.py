"""The ``interlaced`` command: the seed paper's simulation section.

``interlaced [--out DIR] [--estimates {half,nominal}] [--setpoints V ...]
[--hold S] [--format {png,pdf,svg}]`` simulates the paper-style scenario
with the adaptive loop, the same loop with an ideal current and the PID
baseline (`systems.studies.paper.run_paper_scenario`), writes the eight figures
of `systems.figures` and the responses as CSV files, and prints a table
of tracking metrics.

Every bad value ends in one line on standard error naming the option,
with exit code 2, before any simulation and before any folder is made:
a malformed option (argparse), an output folder that cannot take the
files, a set-point beyond the angle the arm's block declares as its bound
(`set_point_problem`), a horizon whose time grid would not fit in memory
(`grid_problem`).  A simulation that fails anyway (a `SimulationError`,
such as the `DivergenceError` of a move too large for the motor, or a
`MemoryError`) ends in one line too, with exit code 1; the output folder
is made only once every run has completed.
"""

import argparse
import os
import pathlib
import sys
import tempfile

from systems.loops.scenarios import (
    ESTIMATE_CHOICES,
    PAPER_HOLD,
    PAPER_SETPOINTS,
)
from systems.simulation.routes.availability import status

# The engine (python-control, numba, matplotlib) is imported once the
# arguments are read: --help, --version and a malformed option answer at
# once (benchmarks/bench_startup.py).

__all__ = ['main', 'FORMATS', 'csv_files', 'set_point_problem',
           'grid_problem', 'GRID_BYTES_PER_SIGNAL']

#: Figure file formats of ``--format``.
FORMATS = ('png', 'pdf', 'svg')

#: Bytes a run keeps per signal and sample: 8 for a float, twice (the
#: solver's record and the response built from it).
GRID_BYTES_PER_SIGNAL = 16

#: Sampling step of the scenario's grid [s] (`setpoint_steps`' default).
_DT = 0.005


def csv_files(runs):
    """File stem -> response, for the CSV files of a `PaperRuns`."""
    return {'adaptive': runs.adaptive, 'pid': runs.pid,
            'adaptive_ideal_current': runs.adaptive_ideal,
            'adaptive_step_detail': runs.step_detail.response}


def _version():
    import systems
    return systems.__version__ or 'unknown (not installed: pip install -e .)'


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


class _Version(argparse.Action):
    """``--version``: the version and the route, as installed (numba
    found, SUNDIALS' libraries found: `status` without loading them)."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"{parser.prog} {_version()}; simulations run on "
              f"{status(load=False)} (as installed; "
              "systems.simulation.routes.status() checks SUNDIALS' build "
              "too)")
        parser.exit()


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors in one line (no usage block)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} "
                  f"({self.prog} --help lists the options)\n")


def set_point_problem(setpoints, loop=None):
    """Why the arm cannot hold one of `setpoints`, or None.

    The arm's block declares the largest angle it can reach (its state
    bound, `blocks.declaration`; 100 rad, 16 turns); a simulation stops at
    that bound with a `DivergenceError`, so a set-point at or past it
    cannot be held by any controller.

    Parameters
    ----------
    setpoints : sequence of float
        Desired angles [rad].
    loop : InterconnectedSystem, optional
        The loop whose angle bound applies (default `adaptive_loop()`).

    Returns
    -------
    str or None
        One line naming the option, the set-point and the bound.
    """
    import blocks
    from systems.loops.builders import adaptive_loop
    loop = adaptive_loop() if loop is None else loop
    bounds = [blocks.declaration(block).state_bounds['theta']
              for block in loop.syslist
              if 'theta' in blocks.declaration(block).state_bounds]
    if not bounds:
        return None
    bound = min(bounds)
    beyond = [v for v in setpoints if abs(v) >= bound]
    if not beyond:
        return None
    return (f"--setpoints {' '.join(f'{v:g}' for v in beyond)}: the arm's "
            f"angle is bounded by {bound:g} rad (its block's declared "
            f"state bound), so no loop can hold a set-point at or beyond "
            f"+-{bound:g} rad")


def grid_problem(setpoints, hold, memory=None, loops=None):
    """Why the scenario's time grid would not fit in memory, or None.

    The grid has ``len(setpoints)*hold/5 ms + 1`` samples; each of the
    three runs keeps its states, outputs and inputs at every sample
    (`GRID_BYTES_PER_SIGNAL` bytes each).

    Parameters
    ----------
    setpoints : sequence of float
        Desired angles [rad].
    hold : float
        Time at each set-point [s].
    memory : int, optional
        Bytes available (default the machine's physical memory, where
        the system says it; without it nothing is refused here).
    loops : sequence, optional
        The loops simulated (default the adaptive loop, with the motor
        and with an ideal current, and the PID loop).

    Returns
    -------
    str or None
        One line naming ``--hold``, the samples and the bytes.
    """
    if memory is None:
        try:
            memory = os.sysconf('SC_PHYS_PAGES') * os.sysconf('SC_PAGE_SIZE')
        except (ValueError, OSError, AttributeError):
            return None
    if loops is None:
        from systems.loops.builders import adaptive_loop, pid_loop
        loops = (adaptive_loop(), adaptive_loop(ideal_current=True),
                 pid_loop())
    samples = len(setpoints) * hold / _DT + 1
    signals = sum(loop.nstates + loop.noutputs + loop.ninputs
                  for loop in loops)
    needed = samples * signals * GRID_BYTES_PER_SIGNAL
    if needed <= memory:
        return None
    return (f"--hold {hold:g}: {len(setpoints)} set-points of {hold:g} s "
            f"make {samples:.3g} samples of {signals} signals, "
            f"{needed / 2**30:.3g} GiB, more than this machine's "
            f"{memory / 2**30:.3g} GiB of memory")


def _parser():
    parser = _Parser(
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
            "(one column per signal; units in a <name>.units.csv file "
            "beside each), and prints a table of tracking "
            "metrics for both loops."))
    parser.add_argument(
        '--version', action=_Version, nargs=0,
        help="show the version and the route simulations take here, "
             "as installed, and exit")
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
    """Why `out` cannot take the files, or None if it can.

    Folders made to try are removed again: the files' folder is made only
    once the simulations have completed.
    """
    if out.exists() and not out.is_dir():
        return f"--out {out}: is a file, not a folder"
    missing = [folder for folder in (out, *out.parents)
               if not folder.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
        if not os.access(out, os.W_OK):
            return f"--out {out}: cannot write there (permission denied)"
    except OSError as error:
        return (f"--out {out}: cannot write there "
                f"({error.strerror or error})")
    finally:
        for folder in missing:
            if folder.is_dir():
                folder.rmdir()
    return None


def _identity_line(runs):
    """How closely the runs meet the Lyapunov identity, in one line."""
    from systems.analysis.metrics import identity_residual
    from systems.loops.signals import signal
    V0 = float(signal(runs.adaptive_ideal, 'V')[0])
    relative = V0 > 0
    ideal, real = (identity_residual(resp, relative)
                   for resp in (runs.adaptive_ideal, runs.adaptive))
    scale = ('relative to V2(0)' if relative
             else 'with V2(0) = 0 (estimates at the true values)')
    return (f"Lyapunov identity, largest |V2(t) - V2(0) + dissipated(t)| "
            f"{scale}: {ideal:.2g} with an ideal current (the solver's "
            f"accuracy), {real:.2g} through the PI current loop")


def _failed(args, error):
    """The one line that ends a run that failed."""
    message = error.args[0] if error.args else type(error).__name__
    hint = ("a shorter --hold or fewer set-points need less memory"
            if isinstance(error, MemoryError) else
            "the plant and gains are the nominal ones, so these options are "
            "what changed: smaller set-point moves ask less of the motor")
    return (f"interlaced: error: the simulation with --setpoints "
            f"{' '.join(f'{v:g}' for v in args.setpoints)} --hold "
            f"{args.hold:g} --estimates {args.estimates} failed "
            f"({type(error).__name__}): {message}; {hint}")


def main(argv=None):
    """Run the ``interlaced`` command.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success; 2 for a bad value (an output folder that cannot be
        written, a set-point the arm cannot hold, a grid too large for
        memory: said in one line on standard error, before any
        simulation); 1 for a simulation that failed (one line too).
        argparse exits with 2 on a malformed option, in one line.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    from systems.errors import SimulationError
    from systems.loops.scenarios import setpoint_steps
    problem = (set_point_problem(args.setpoints)
               or grid_problem(args.setpoints, args.hold))
    if problem is None:
        try:
            setpoint_steps(args.setpoints, args.hold)
        except ValueError as error:
            problem = f"--hold {args.hold:g}: {error}"
    problem = problem or _unusable_folder(args.out)
    if problem is not None:
        print(f"interlaced: error: {problem}", file=sys.stderr)
        return 2
    # Headless: select Agg before any figure exists.
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from systems.figures import paper_figures
    from systems.simulation.options import DEFAULT_TOLERANCES
    from systems.studies.paper import (
        metrics_table,
        run_paper_scenario,
        units_path,
        write_response_csv,
    )

    tolerances = ', '.join(f'{k} {v:g}' for k, v in DEFAULT_TOLERANCES.items())
    print(f"Simulating set-points "
          f"{', '.join(f'{v:g}' for v in args.setpoints)} rad, "
          f"{args.hold:g} s each, initial estimates '{args.estimates}' "
          f"({tolerances}):", flush=True)
    try:
        runs = run_paper_scenario(
            args.estimates, setpoints=args.setpoints, hold=args.hold,
            progress=lambda text: print(text, end='', flush=True))
    except (SimulationError, MemoryError) as error:
        print(flush=True)
        print(_failed(args, error), file=sys.stderr)
        return 1

    args.out.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, fig in paper_figures(**runs._asdict()).items():
        path = args.out / f'{stem}.{args.format}'
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    for stem, resp in csv_files(runs).items():
        path = args.out / f'{stem}.csv'
        write_response_csv(resp, path)
        written += [path, units_path(path)]

    print()
    print(metrics_table({'adaptive': runs.adaptive, 'PID': runs.pid}))
    print()
    print(_identity_line(runs))
    print()
    print(f"Wrote {len(written)} files to {args.out.resolve()}:")
    for path in written:
        print(f"  {path}")
    return 0
