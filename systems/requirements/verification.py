"""Verify loops against requirements over plant variants: a test suite.

`verify` is a `systems.sweep` whose measure is the requirements' margins
(`systems.requirements.Margins`): the same checks before the first run,
executor, store (records keyed by the requirements, resumable) and
progress bar.  It returns a `systems.requirements.report.VerifyReport`.

Margins are evaluated at the points of the simulation's output grid:
the given time points refined so that no two consecutive points are more
than `resolution` apart (`refine`; 0.5 ms by default, half the nominal
current loop's 1 ms time constant), with every instant where a run
restarts besides (the samples of a digital controller, the jumps of a
set-point given as steps: a command's jump and the voltage's spike are
at those instants, whatever the grid), and the set-point interpolated
linearly on it as `simulate` interpolates it (steps stay steps).  A 1 ms
current spike between the 5 ms samples of the paper's scenario is seen
at three points or more; a feature shorter than the resolution that
starts at no such instant can pass unseen.

``python -m systems.studies.drive_check`` prints the report of the
toolbox's four comparison loops over the study's grid against a drive's
requirements (`systems.requirements.drive`).
"""

import math
from collections.abc import Mapping

import numpy as np

from systems.errors import UnknownNameError
from systems.loops.steps import Steps
from systems.requirements.cases import (
    check_columns,
    check_variants,
    value_names,
)
from systems.requirements.kinds import Margins, Requirement
from systems.requirements.report import VerifyReport
from systems.simulation.arguments import time_and_setpoint
from systems.simulation.options import SimulationOptions
from systems.simulation.schedule import SNAP, restart_instants
from systems.sweeps.sweep import sweep

__all__ = ['verify', 'refine', 'restarts', 'named_requirements',
           'check_signals', 'RESOLUTION']

#: Default resolution of the output grid on which margins are evaluated
#: [s]: half the nominal current loop's time constant.
RESOLUTION = 0.5e-3


def refine(timepts, v, resolution=RESOLUTION, instants=()):
    """Time points refined to `resolution`, and `v` interpolated on them.

    Parameters
    ----------
    timepts, v : array_like
        As `simulate` takes them (checked as it checks them).
    resolution : float or None
        Largest spacing of the refined grid [s]; None keeps `timepts`.
    instants : array_like, optional
        Times [s] the grid must hold besides (those within the span): the
        restarts of a run (`systems.simulation.schedule.
        restart_instants`), where a sampled command or the set-point
        jumps.

    Returns
    -------
    timepts : ndarray
        Every given time point, in each interval the fewest evenly spaced
        points that make the spacing at most `resolution`, and every one
        of `instants` (one within `SNAP` of a grid point is that point).
    v : ndarray or Steps
        `v` linearly interpolated (the input `simulate` would apply
        anyway); a set-point given as steps stays the same steps, on the
        new grid.
    """
    given = v if isinstance(v, Steps) else None
    timepts, v = time_and_setpoint(timepts, v)
    fine = timepts
    if resolution is not None:
        resolution = float(resolution)
        if not (0 < resolution < math.inf):
            raise ValueError(f"resolution must be positive and finite, got "
                             f"{resolution}")
        steps = np.maximum(1, np.ceil(np.diff(timepts) / resolution
                                      * (1 - 1e-12)).astype(int))
        fractions = np.concatenate([np.arange(n) / n for n in steps])
        start = np.repeat(timepts[:-1], steps)
        fine = np.append(start + fractions * np.repeat(np.diff(timepts),
                                                       steps), timepts[-1])
    fine = _with_instants(fine, np.asarray(instants, dtype=float))
    if given is not None:
        return fine, given.on(fine)
    return fine, np.interp(fine, timepts, v)


def _with_instants(grid, instants):
    """`grid` with the `instants` within its span that it lacks."""
    tolerance = SNAP * max(1.0, abs(grid[0]), abs(grid[-1]))
    instants = instants[(instants > grid[0]) & (instants < grid[-1])]
    if not instants.size:
        return grid
    k = np.clip(np.searchsorted(grid, instants), 1, grid.size - 1)
    apart = np.minimum(np.abs(grid[k] - instants),
                       np.abs(grid[k - 1] - instants)) > tolerance
    return np.union1d(grid, instants[apart])


def restarts(loops, timepts, v):
    """Every instant where a run of one of `loops` restarts (its samples,
    the set-point's jumps) over `timepts`: the points `verify` adds to its
    grid, so that a sampled command's jump is seen where it happens."""
    steps = v if isinstance(v, Steps) else None
    t0, tf = float(np.min(timepts)), float(np.max(timepts))
    times = [restart_instants(loop, t0, tf, steps) for loop in loops]
    return np.unique(np.concatenate(times)) if times else np.zeros(0)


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
        Name to closed loop, as `sweep` takes them (at least one).
    variants : list of dict
        Parameter overrides (`physical_grid`, `study_grid`, ...): at
        least one, and no label twice (a check by label reaches one
        variant).
    timepts, v : array_like
        Time points and set-point of the scenario.
    requirements : dict or sequence
        Name to `systems.requirements.Requirement`, or requirements named
        by their own ``name``; no name may be a column of the report's
        table (``loop``, ``variant``, ``error``, a factor or parameter a
        variant sets: `systems.requirements.cases.check_columns`).
    estimates, executor, store, study, batch_size
        As `sweep` takes them; the records hold the margins by
        requirement name, keyed by the requirements (a store resumes).
    progress : bool, optional
        A progress bar, as `sweep` shows it (off by default: a test
        suite's output stays clean).
    resolution : float or None, optional
        Largest spacing of the output grid on which the margins are
        evaluated [s] (`refine`); None evaluates them at `timepts` (and,
        in either case, at every instant where a run restarts:
        `restarts`).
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
        Before any run, as `sweep` raises them; for requirements that are
        not `Requirement` objects, are named twice or are named as a
        column of the table; for no loop, no variant, or a label that two
        variants carry (`systems.requirements.cases.check_variants`).
    """
    options = SimulationOptions.given(options, simulate_kwargs, 'verify')
    requirements = named_requirements(requirements)
    if not isinstance(loops, Mapping):
        raise TypeError(f"loops must be a dict of name to closed loop, got "
                        f"{type(loops).__name__}")
    if not loops:
        raise ValueError("loops is empty: give at least one, e.g. "
                         "{'pid': systems.pid_loop()}")
    for name, loop in loops.items():
        check_signals(name, loop, requirements)
    variants = list(variants)
    check_variants(variants)
    check_columns([name for name, _ in requirements], value_names(variants))
    fine, v_fine = refine(timepts, v, resolution,
                          restarts(loops.values(), timepts, v))
    records = sweep(loops, variants, fine, v_fine, estimates=estimates,
                    executor=executor, progress=progress,
                    measure=Margins(requirements), store=store, study=study,
                    batch_size=batch_size, options=options)
    return VerifyReport.from_records(records, loops, variants,
                                     requirements, resolution)

