"""Verify loops against requirements over plant variants: a test suite.

`verify` is a `systems.sweep` whose measure is the requirements' margins
(`systems.requirements.Margins`): the same checks before the first run,
executor, store (records keyed by the requirements, resumable) and
progress bar.  It returns a `systems.verify_report.VerifyReport`.

Margins are evaluated at the points of the simulation's output grid:
the given time points refined so that no two consecutive points are more
than `resolution` apart (`refine`; 0.5 ms by default, half the nominal
current loop's 1 ms time constant), with the set-point interpolated
linearly on it as `simulate` interpolates it.  A 1 ms current spike
between the 5 ms samples of the paper's scenario is seen at three points
or more; a feature shorter than the resolution can pass unseen.

``python -m systems.verify`` prints the report of the toolbox's four
comparison loops over the study's grid against a drive's requirements.
"""

import argparse
import math
from collections.abc import Mapping

import numpy as np

from ..errors import UnknownNameError
from ..requirements import Margins, Requirement
from ..sweep import sweep
from ..validation import time_and_setpoint
from ..verify_report import VerifyReport

__all__ = ['verify', 'refine', 'named_requirements', 'check_signals',
           'RESOLUTION', 'main']

#: Default resolution of the output grid on which margins are evaluated
#: [s]: half the nominal current loop's time constant.
RESOLUTION = 0.5e-3


def refine(timepts, v, resolution=RESOLUTION):
    """Time points refined to `resolution`, and `v` interpolated on them.

    Parameters
    ----------
    timepts, v : array_like
        As `simulate` takes them (checked as it checks them).
    resolution : float or None
        Largest spacing of the refined grid [s]; None keeps `timepts`.

    Returns
    -------
    timepts, v : ndarray
        Every given time point, and in each interval the fewest evenly
        spaced points that make the spacing at most `resolution`; `v`
        linearly interpolated (the input `simulate` would apply anyway).
    """
    timepts, v = time_and_setpoint(timepts, v)
    if resolution is None:
        return timepts, v
    resolution = float(resolution)
    if not (0 < resolution < math.inf):
        raise ValueError(f"resolution must be positive and finite, got "
                         f"{resolution}")
    steps = np.maximum(1, np.ceil(np.diff(timepts) / resolution
                                  * (1 - 1e-12)).astype(int))
    fractions = np.concatenate([np.arange(n) / n for n in steps])
    start = np.repeat(timepts[:-1], steps)
    fine = np.append(start + fractions * np.repeat(np.diff(timepts), steps),
                     timepts[-1])
    return fine, np.interp(fine, timepts, v)


def named_requirements(requirements):
    """``((name, Requirement), ...)`` from a dict or a sequence of them."""
    if isinstance(requirements, Requirement):
        requirements = [requirements]
    pairs = list(requirements.items()) if isinstance(requirements, Mapping) \
        else [(getattr(r, 'name', None), r) for r in requirements]
    if not pairs:
        raise ValueError("requirements must name at least one requirement")
    for name, requirement in pairs:
        if not isinstance(requirement, Requirement):
            raise TypeError(
                f"requirement {name!r} must be a systems.requirements "
                f"Requirement (peak, tracks, ...), got {requirement!r:.60}")
        if not isinstance(name, str):
            raise TypeError(f"requirement names must be strings, got "
                            f"{name!r}")
    names = [name for name, _ in pairs]
    twice = sorted({name for name in names if names.count(name) > 1})
    if twice:
        raise ValueError(f"requirements named twice: {twice}; give them "
                         "as a dict of distinct names")
    return tuple(pairs)


def check_signals(name, loop, requirements):
    """Refuse, before any run, a requirement on a signal `loop` lacks."""
    available = [*loop.output_labels, 'v']
    for label, requirement in requirements:
        missing = sorted(requirement.signals() - set(available))
        if missing:
            raise UnknownNameError(
                f"signal of requirement {label!r} in loop '{name}'",
                missing, available)


def verify(loops, variants, timepts, v, requirements, *, estimates=None,
           executor=None, progress=False, store=None, study=None,
           resolution=RESOLUTION, batch_size=None, **simulate_kwargs):
    """Check every loop on every variant against every requirement.

    Parameters
    ----------
    loops : dict
        Name to closed loop, as `sweep` takes them.
    variants : list of dict
        Parameter overrides (`physical_grid`, `study_grid`, ...).
    timepts, v : array_like
        Time points and set-point of the scenario.
    requirements : dict or sequence
        Name to `systems.requirements.Requirement`, or requirements named
        by their own ``name``.
    estimates, executor, store, study, batch_size
        As `sweep` takes them; the records hold the margins by
        requirement name, keyed by the requirements (a store resumes).
    progress : bool, optional
        A progress bar, as `sweep` shows it (off by default: a test
        suite's output stays clean).
    resolution : float or None, optional
        Largest spacing of the output grid on which the margins are
        evaluated [s] (`refine`); None evaluates them at `timepts` only.
    **simulate_kwargs
        `simulate`'s options, as `sweep` takes them.

    Returns
    -------
    VerifyReport
        Margins by loop, variant and requirement; a run that diverged has
        margin ``-inf`` and keeps its error.

    Raises
    ------
    UnknownNameError
        Before any run, for a requirement on a signal a loop lacks.
    TypeError, ValueError
        Before any run, as `sweep` raises them, and for requirements
        that are not `Requirement` objects or are named twice.
    """
    requirements = named_requirements(requirements)
    if not isinstance(loops, Mapping):
        raise TypeError(f"loops must be a dict of name to closed loop, got "
                        f"{type(loops).__name__}")
    for name, loop in loops.items():
        check_signals(name, loop, requirements)
    variants = list(variants)
    fine, v_fine = refine(timepts, v, resolution)
    records = sweep(loops, variants, fine, v_fine, estimates=estimates,
                    executor=executor, progress=progress,
                    measure=Margins(requirements), store=store, study=study,
                    batch_size=batch_size, **simulate_kwargs)
    return VerifyReport.from_records(records, tuple(loops), variants,
                                     requirements, resolution)


def drive_requirements():
    """The requirements of `main`: a 10 A, 24 V drive and the tracking.

    ``|i| <= 10 A``, ``|u| <= 24 V``, ``|theta - yr| <= 0.05 rad`` from
    1.5 s after each move, within 0.02 rad of the set-point 2.5 s after
    each move, overshoot at most 5 %.
    """
    from ..requirements import overshoot, peak, settles, tracks
    return {'current <= 10 A': peak('i', 10.0),
            'voltage <= 24 V': peak('u', 24.0),
            'tracks to 0.05 rad': tracks(0.05, after=1.5),
            'settles to 0.02 rad': settles(2.5, 0.02),
            'overshoot <= 5 %': overshoot(5.0)}


def main(argv=None):
    """Print the report of the comparison loops over the study's grid."""
    from ..comparisons import comparison_loops
    from ..scenarios import setpoint_steps
    from ..studies import REPEATED_HOLD, REPEATED_MOVES, study_grid
    parser = argparse.ArgumentParser(
        prog='python -m systems.verify',
        description="The toolbox's four comparison loops over the plant "
                    "grid of systems.studies, against a drive's "
                    "requirements (systems.verify.drive_requirements).")
    parser.add_argument('--store', default=None,
                        help='a sweep store (SQLite file) to keep the runs')
    parser.add_argument('--resolution', type=float, default=RESOLUTION * 1e3,
                        help='largest spacing of the output grid the '
                             'margins are evaluated on [ms] (default: '
                             '%(default)g; 0: the 5 ms samples only)')
    parser.add_argument('--figure', default=None,
                        help='write the heat map of the voltage margin '
                             'over payload and friction to this file')
    args = parser.parse_args(argv)
    if args.resolution < 0:
        parser.error(f"--resolution must be 0 or more, got {args.resolution}")
    timepts, v = setpoint_steps(REPEATED_MOVES, REPEATED_HOLD)
    report = verify(comparison_loops(), study_grid(), timepts, v,
                    drive_requirements(), store=args.store,
                    resolution=args.resolution * 1e-3 or None)
    print(report.summary())
    if args.figure:
        report.figure('voltage <= 24 V').savefig(args.figure)
    return report


if __name__ == '__main__':
    main()
