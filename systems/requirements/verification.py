"""Verify loops against requirements over plant variants: a test suite.

`verify` is a `systems.sweep` whose measure is the requirements' margins
(`systems.requirements.Margins`): the same checks before the first run,
executor, store (records keyed by the requirements, resumable) and
progress bar.  It returns a `systems.requirements.report.VerifyReport`.

Where margins are evaluated (`margin_grid`; simulate's
``resolve_extremes``):

* on the CVODE route, at the solver's own steps: every step it accepts,
  the given time points, and just before and after every instant where a
  run restarts (the samples of a digital controller, the jumps of a
  set-point given as steps), with the signals' slopes there; between two
  of them the requirements find the peaks of each signal's cubic
  (`systems.requirements.extremes`).  A 1 ms current spike between the
  5 ms samples of the paper's scenario is seen with no grid, as a 0.05 ms
  grid sees it (`tests/test_extremes.py`: every grid's margin is at
  least the steps' margin and approaches it as the grid is refined).
  A block's own pulse in time, shorter than the steps the solver takes
  there, is felt by no state: a loop with a kernel that reads its time
  (`blocks.Kernel.reads_time`) is reported on the grid of the other
  routes besides its steps (`systems.simulation.grids.steps_suffice`);
* on the other routes, at the given time points refined so that no two
  consecutive points are more than `resolution` apart (`refine`; 0.5 ms
  by default, half the nominal current loop's 1 ms time constant), with
  every restart instant besides, the set-point interpolated linearly on
  it as `simulate` interpolates it (steps stay steps); a feature shorter
  than the resolution that starts at no such instant can pass unseen.

``resolution=None`` evaluates the margins at the given time points and
the restart instants only, on every route.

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
from systems.simulation.grids import RESOLUTION, refine
from systems.simulation.options import SimulationOptions
from systems.simulation.schedule import restart_instants
from systems.sweeps.sweep import sweep

__all__ = ['verify', 'refine', 'restarts', 'margin_grid',
           'named_requirements', 'check_signals', 'RESOLUTION']

def restarts(loops, timepts, v):
    """Every instant where a run of one of `loops` restarts (its samples,
    the set-point's jumps) over `timepts`: the points `verify` adds to its
    grid, so that a sampled command's jump is seen where it happens."""
    steps = v if isinstance(v, Steps) else None
    t0, tf = float(np.min(timepts)), float(np.max(timepts))
    times = [restart_instants(loop, t0, tf, steps) for loop in loops]
    return np.unique(np.concatenate(times)) if times else np.zeros(0)


def margin_grid(loops, timepts, v, resolution, options, caller):
    """The time points, set-point and options of runs whose margins are
    taken at `resolution` (see the module notes): with a resolution, the
    time points as given and options that resolve the extremes between
    them (``resolve_extremes``: the solver's steps where the route
    reports them, else the points refined to `resolution`); without,
    the time points and every instant where a run restarts.

    Raises
    ------
    TypeError
        Where `options` set ``resolve_extremes`` themselves: `caller`
        takes it as its `resolution`.
    """
    if options.resolve_extremes is not None:
        raise TypeError(
            f"{caller}() takes the resolution of its margins as "
            f"resolution=, not as resolve_extremes= (given "
            f"{options.resolve_extremes!r})")
    if resolution is None:
        fine, v_fine = refine(timepts, v, None, restarts(loops, timepts, v))
        return fine, v_fine, options
    resolution = float(resolution)
    if not (0 < resolution < math.inf):
        raise ValueError(f"resolution must be positive and finite, got "
                         f"{resolution}")
    return timepts, v, options.replace(resolve_extremes=resolution)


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
        On a route that reports its solver's steps (CVODE) the margins are
        taken at those steps and the peaks between them (see the module
        notes), whatever the resolution; on the others, the largest
        spacing of the output grid on which they are evaluated [s]
        (`refine`).  None evaluates them at `timepts` on every route (and,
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
    fine, v_fine, options = margin_grid(loops.values(), timepts, v,
                                        resolution, options, 'verify')
    records = sweep(loops, variants, fine, v_fine, estimates=estimates,
                    executor=executor, progress=progress,
                    measure=Margins(requirements), store=store, study=study,
                    batch_size=batch_size, options=options)
    return VerifyReport.from_records(records, loops, variants,
                                     requirements, resolution)

