"""Verify loops against requirements over plant variants: a test suite.

`verify` is a `systems.sweep` whose measure is the requirements' margins
(`systems.requirements.Margins`): the same checks before the first run,
executor, store (records keyed by the requirements, resumable) and
progress bar.  It returns a `systems.requirements.report.VerifyReport`.

Margins are evaluated at the points of the simulation's output grid:
the given time points refined so that no two consecutive points are more
than `resolution` apart (`refine`; 0.5 ms by default, half the nominal
current loop's 1 ms time constant), with the set-point interpolated
linearly on it as `simulate` interpolates it.  A 1 ms current spike
between the 5 ms samples of the paper's scenario is seen at three points
or more; a feature shorter than the resolution can pass unseen.

``python -m systems.studies.drive_check`` prints the report of the
toolbox's four comparison loops over the study's grid against a drive's
requirements (`systems.requirements.drive`).
"""

import math
from collections.abc import Mapping

import numpy as np

from systems.errors import UnknownNameError
from systems.loops.steps import Steps
from systems.requirements.kinds import Margins, Requirement
from systems.requirements.report import VerifyReport
from systems.simulation.arguments import time_and_setpoint
from systems.simulation.options import SimulationOptions
from systems.sweeps.sweep import sweep

__all__ = ['verify', 'refine', 'named_requirements', 'check_signals',
           'RESOLUTION']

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
    timepts : ndarray
        Every given time point, and in each interval the fewest evenly
        spaced points that make the spacing at most `resolution`.
    v : ndarray or Steps
        `v` linearly interpolated (the input `simulate` would apply
        anyway); a set-point given as steps stays the same steps, on the
        new grid.
    """
    given = v if isinstance(v, Steps) else None
    timepts, v = time_and_setpoint(timepts, v)
    if resolution is None:
        return timepts, v if given is None else given.on(timepts)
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
    if given is not None:
        return fine, given.on(fine)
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
           resolution=RESOLUTION, batch_size=None, options=None,
           **simulate_kwargs):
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
    options, **simulate_kwargs
        `simulate`'s options, as `sweep` takes them (a
        `SimulationOptions`, or its keywords).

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
    options = SimulationOptions.given(options, simulate_kwargs, 'verify')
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
                    batch_size=batch_size, options=options)
    return VerifyReport.from_records(records, tuple(loops), variants,
                                     requirements, resolution)

