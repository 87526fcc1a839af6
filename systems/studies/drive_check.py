"""The drive check: loops against a drive's requirements, in one command.

``python -m systems.verify`` (the same command as ``python -m
systems.studies.drive_check``) prints the report of loops over the
variation study's plant grid (`systems.studies.variation.study_grid`) on
its scenario (`REPEATED_MOVES`, each held `REPEATED_HOLD`) against the
requirements of a 10 A, 24 V positioning drive
(`systems.requirements.drive.drive_requirements`), and exits with 1 when
a check fails, 0 when every one passes.

The loops are the toolbox's four comparison loops
(`systems.comparison_loops`), or yours: ``--loop mymodule:make_loop``
imports ``mymodule`` (from the current directory too, as ``python -m``
finds modules) and calls ``make_loop()`` for a closed loop, a
``control.InterconnectedSystem`` as `systems.closed_loop` builds it;
``--loop`` may be given more than once.  A ``--loop`` without ``:``, a
module that is not found, a function it does not have, a function that
needs arguments or returns no loop, and a loop without a signal the
requirements read each end in one line on standard error with exit code
2, before any run.  An error raised inside your module or function is
yours and shows as Python shows it.
"""

import argparse
import importlib
import inspect
import os
import sys

from systems.errors import UnknownNameError
from systems.loops.comparisons import comparison_loops
from systems.loops.scenarios import setpoint_steps
from systems.requirements.drive import drive_requirements
from systems.requirements.verification import RESOLUTION, verify
from systems.studies.variation import REPEATED_HOLD, REPEATED_MOVES, study_grid

__all__ = ['main', 'command']

_PROG = 'python -m systems.verify'


class _LoopSpecError(Exception):
    """A ``--loop`` that names no loop: the one line that says why."""


def _load_loop(spec):
    """The loop that ``module:function`` makes, by importing and calling.

    `_LoopSpecError` for a `spec` without ``:``, a module not found (not
    one found that fails to import another: that error is the module's
    own), a function it lacks, one that needs arguments or that returns
    no `InterconnectedSystem`; what the module or the function raise
    reaches the caller as itself.
    """
    import control as ct

    name, _, function = spec.partition(':')
    if not name or not function:
        raise _LoopSpecError(
            f"{spec!r} is not module:function (the module, a colon and the "
            "function that returns the loop, e.g. mymodule:make_loop)")
    module = _imported(name)
    make = getattr(module, function, None)
    if make is None:
        raise _LoopSpecError(
            f"module {name!r} ({module.__file__}) has no {function!r}; "
            f"its functions: {', '.join(_functions(module)) or 'none'}")
    if not callable(make):
        raise _LoopSpecError(
            f"{spec} is {make!r:.60} (type {type(make).__name__}), not a "
            "function")
    try:
        inspect.signature(make).bind()
    except TypeError:
        raise _LoopSpecError(
            f"{spec} takes arguments {inspect.signature(make)}; --loop "
            "calls it with none (wrap it in a function that sets them)"
        ) from None
    except ValueError:                  # no signature (a builtin): try it
        pass
    loop = make()
    if not isinstance(loop, ct.InterconnectedSystem):
        raise _LoopSpecError(
            f"{spec}() returned {loop!r:.60} (type {type(loop).__name__}), "
            "not a closed loop (a control.InterconnectedSystem, as "
            "systems.closed_loop builds it)")
    return loop


def _imported(name):
    """The module `name`, looked for in the current directory first."""
    here = os.getcwd()
    added = here not in sys.path and '' not in sys.path
    if added:
        sys.path.insert(0, here)
    importlib.invalidate_caches()
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as error:
        if error.name is None or not (name + '.').startswith(
                error.name + '.'):
            raise                       # the module's own missing import
        path = ('; give the module\'s name, not its file'
                if name.endswith('.py') or os.sep in name else '')
        raise _LoopSpecError(
            f"no module named {error.name!r} in the current directory "
            f"({here}) or on sys.path{path}") from None
    finally:
        if added:
            sys.path.remove(here)


def _functions(module):
    return sorted(key for key, value in vars(module).items()
                  if inspect.isfunction(value) and not key.startswith('_')
                  and value.__module__ == module.__name__)


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors in one line (no usage block)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} "
                  f"({self.prog} --help lists the options)\n")


def _parser(prog):
    parser = _Parser(
        prog=prog,
        description="Loops over the plant grid of systems.studies.variation "
                    "against a drive's requirements (systems.requirements."
                    "drive.drive_requirements): the toolbox's four "
                    "comparison loops, or yours (--loop). Prints the report; "
                    "exits with 1 when a check fails.")
    parser.add_argument('--loop', metavar='MODULE:FUNCTION', action='append',
                        help='check the loop that FUNCTION() in MODULE '
                             'returns (imported from the current directory '
                             'too) instead of the comparison loops; may be '
                             'given more than once')
    parser.add_argument('--store', default=None,
                        help='a sweep store (SQLite file) to keep the runs')
    parser.add_argument('--resolution', type=float, default=RESOLUTION * 1e3,
                        help='largest spacing of the output grid the '
                             'margins are evaluated on [ms] (default: '
                             '%(default)g; 0: the 5 ms samples only)')
    parser.add_argument('--figure', default=None,
                        help='write the heat map of the voltage margin '
                             'over payload and friction to this file')
    return parser


def main(argv=None, prog=_PROG):
    """Print the report of the loops over the study's grid.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).
    prog : str, optional
        The command's name in its messages.

    Returns
    -------
    VerifyReport
        The report printed.  A bad option or ``--loop`` exits (with
        `SystemExit`, code 2) in one line before any run.
    """
    parser = _parser(prog)
    args = parser.parse_args(argv)
    if args.resolution < 0:
        parser.error(f"--resolution must be 0 or more, got {args.resolution}")
    loops = comparison_loops()
    if args.loop:
        loops = {}
        for spec in args.loop:
            try:
                loops[spec] = _load_loop(spec)
            except _LoopSpecError as error:
                parser.exit(2, f"{prog}: error: --loop {spec}: {error}\n")
    timepts, v = setpoint_steps(REPEATED_MOVES, REPEATED_HOLD)
    try:
        report = verify(loops, study_grid(), timepts, v,
                        drive_requirements(), store=args.store,
                        resolution=args.resolution * 1e-3 or None)
    except UnknownNameError as error:   # before any run
        parser.exit(2, f"{prog}: error: {error.args[0]}\n")
    print(report.summary())
    if args.figure:
        report.figure('voltage <= 24 V').savefig(args.figure)
    return report


def command(argv=None, prog=_PROG):
    """Run the command: 0 when every check passes, 1 when one fails."""
    return 0 if main(argv, prog).passed else 1


if __name__ == '__main__':
    sys.exit(command(prog=f'python -m {__spec__.name}'))
