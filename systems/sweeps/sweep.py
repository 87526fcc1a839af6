"""Parameter sweeps: every loop on every variant, one record each.

`sweep` checks everything before the first run (each loop, variant and option
as `simulate` would, the keywords, the store, that the loops can be sent to the
executor's workers), keys each run by what determines it
(`systems.sweeps.fingerprint`), reuses what the store holds under the same
keys, and hands the rest to `systems.sweeps.dispatch`, which runs them as tasks
(`systems.sweeps.tasks`) on the executor (`systems.sweeps.executors`) and
writes each record as its task completes (`systems.sweeps.store`).
"""

from collections.abc import Mapping

import control as ct

from systems.analysis.metrics import metrics
from systems.loops.checks import validate_variants
from systems.loops.initial import estimates_dict, takes_estimates
from systems.simulation.arguments import CheckedRun, check_count
from systems.simulation.grids import steps_suffice
from systems.simulation.options import SimulationOptions
from systems.sweeps.dispatch import (
    CHUNK,
    Dispatch,
    IncompleteSweepError,
    MeasureError,
    Memory,
)
from systems.sweeps.executors import as_pool
from systems.sweeps.fingerprint import (
    canonical,
    digest,
    loop_fingerprint,
    run_keys,
)
from systems.sweeps.records import make_record, measure_name, storable
from systems.sweeps.store import Member, Store, close_after
from systems.sweeps.tasks import ship, simulation_route

__all__ = ['sweep', 'CHUNK', 'IncompleteSweepError', 'MeasureError']

class _Loop:
    """One loop of a sweep, checked: its runs' options, keys and path.

    ``keys`` hash what determines each run where the sweep has a store;
    without one they only tell the runs apart.
    """

    def __init__(self, name, loop, variants, timepts, v, estimates, options,
                 measure_key):
        if not isinstance(name, str):
            raise TypeError(f"loop names must be strings, got {name!r}")
        if not isinstance(loop, ct.InterconnectedSystem):
            raise TypeError(
                f"loop '{name}' must be a closed loop (a control."
                "InterconnectedSystem: systems.adaptive_loop(), pid_loop(), "
                f"closed_loop()), got {type(loop).__name__} {loop!r:.60}")
        validate_variants(loop, variants, name)
        self.name, self.loop, self.options = name, loop, options
        self.estimates = estimates if estimates is not None and \
            takes_estimates(loop) else None
        run = CheckedRun(      # simulate's own checks
            loop, timepts, v, self.estimates, options)
        self.timepts = run.timepts       # a set-point given as steps
        self.v = run.v if run.steps is None else run.steps.on(run.timepts)
        route = simulation_route(loop, options)
        self.path, self.method = route.path, route.method
        if measure_key is None:
            self.keys = [f'{name}/{index}' for index in range(len(variants))]
            return
        settings = {**run.settings(steps_suffice(
                        loop, route.route.reports_steps)),
                    'path': self.path,
                    'method': self.method, 'measure': measure_key}
        self.keys = run_keys(loop_fingerprint(loop), settings, variants)


def _shipped(plan, measure):
    try:
        return ship(plan.loop, measure)
    except Exception as error:
        raise TypeError(
            f"loop '{plan.name}' or the measure cannot be sent to the "
            f"executor's workers ({type(error).__name__}: {error}); run "
            "without an executor") from error


def sweep(loops, variants, timepts, v, *, estimates=None, executor=None,
          progress=True, measure=None, measure_version=None, store=None,
          study=None, batch_size=None, options=None, **simulate_kwargs):
    """Simulate every loop on every variant and record the measure of each.

    Parameters
    ----------
    loops : dict
        Name to closed loop (e.g. ``{'adaptive': adaptive_loop(),
        'pid': pid_loop()}``).
    variants : list of dict
        Parameter overrides, any names `simulate` takes (plant parameters,
        gains); a `Variant` also gives its label and factors.
    timepts, v : array_like
        Time points and set-point, as for `simulate`, shared by all runs.
    estimates : dict, optional
        Initial estimates, applied to the loops that have an adaptive law.
    executor : optional
        Runs the tasks: a `concurrent.futures.Executor` (a process pool),
        a Dask ``distributed.Client``, or a `RayExecutor`; in this process,
        one task after the other, when None.  Workers only compute; this
        process writes.  A task holds several runs of a loop (integrated
        together), so that a pool is not slower than running here.
    progress : bool, optional
        Show a progress bar of runs done and failed (tqdm: a widget in a
        notebook where ipywidgets is installed, text otherwise).
    measure : callable, optional
        Maps a response to the record's ``metrics`` (`metrics` by
        default); its value must be storable (JSON types; numpy numbers
        and arrays are converted, arrays and tuples to lists).  It runs
        where the simulation runs: only its value travels back.  With a
        store, what the measure computes is part of each record's key:
        its code, default values, the values of its closure cells and of
        the module constants it reads (numbers, strings, tuples, arrays),
        followed through the functions and constants it reaches in the
        user's own modules (any module outside the standard library and
        the installed packages, a notebook's included; an installed
        package counts by its version); a callable object by its class's
        methods and its attributes, a bound method by its function and
        instance, a ``functools.partial`` by its function and arguments.
        An object of the user's own class that it reads is followed to
        its attributes; module-level lists, dicts and sets it reads, and
        objects of installed packages' classes, are named by their type
        only (caches, counters and loggers more often than settings): a
        setting that decides its value belongs in a constant, a default
        argument or an attribute.
    measure_version : str, optional
        A version of the measure, declared for what its key cannot see
        (a file or a database it reads, a value it fetches): part of each
        record's key, so that a new version recomputes the records.
    store : str or path, optional
        An SQLite file (`systems.sweeps.store`) to which each record is written
        as its run finishes, under a key that hashes everything that determines
        it (`systems.sweeps.fingerprint`: the loop, the variant, time grid,
        set-point, initial state, options, simulation path, measure and the
        toolbox's source).  Runs the store holds under the same key are not run
        again: calling the same sweep again resumes it, and any change
        recomputes.  Several studies, and several processes sweeping one study
        (each run is computed once), share a file.
    study : str, optional
        The study's name in the store (`load_records` selects by it); a
        later call with the same name redefines the study as its own runs
        (the former runs' records stay in the store, reusable).  By
        default a name made from the study's content.
    batch_size : int, optional
        Variants of a loop per task, integrated together; 1 runs every variant
        alone (`simulate`).  The first run goes alone, here.  By default 64 per
        task without an executor; with one, about one task per worker (at most
        64 runs), each with at least `systems.sweeps.dispatch.LEAST_RUNS` runs
        of the loop's path (about half a second of work): runs left that would
        not fill two such tasks run here, which no executor would beat.
        Counted, never timed: the same sweep forms the same tasks on any load.
    options : SimulationOptions, optional
        `simulate`'s options as one value, instead of the keywords.
    **simulate_kwargs
        `simulate`'s options (``solve_ivp_method``, ``solve_ivp_kwargs``,
        ``initial_state``, ``state_bounds``, ``step_budget``, ``path``,
        ``resolve_extremes``).

    Returns
    -------
    list of dict
        One record per (loop, variant), loops outermost, in the given
        order (`systems.sweeps.records`): ``study`` (None without a store),
        ``loop``, ``index`` (of the variant), ``label``, ``factors``,
        ``params``, ``ok``, ``error`` (None, or ``'DivergenceError: ...'``
        for a run whose simulation failed: a result, stored) and
        ``metrics`` (the measure's value; None for a failed run).

    Raises
    ------
    TypeError, ValueError, UnknownNameError
        Before any run: a loop that is not a closed loop, a variant that
        a loop refuses, `timepts`, `v`, `estimates` or an option that
        `simulate` would refuse, an unknown keyword (``solve_ivp_methd``),
        a file that is not a store or cannot be written (`StoreError`), a
        loop or measure that cannot be keyed (`FingerprintError`) or sent
        to the executor's workers.
    Exception
        The error a run raised, as itself (its own type and message,
        whichever executor ran it): a simulation's error that is not a
        `SimulationError` (a bug in a block), or the measure's (nothing is
        stored for that run).  Its ``stopped_sweep``
        (`systems.errors.StoppedSweep`) and a note say which run, how many
        finished (all kept), where, and that calling again resumes; from a
        worker, another note holds the traceback there.
    MeasureError
        When the measure returns a value that a store cannot hold
        (nothing is stored for that run).
    IncompleteSweepError
        When the executor fails (a killed worker of a process pool, a
        failing submit) or the store cannot be written; it says how many
        runs finished (all kept), where, and that calling again resumes.
        A failure to close the store after any of these is the error's
        ``close_error`` (and in its notes), never raised in its place.
    KeyboardInterrupt
        Ctrl-C, every finished run kept.
    """
    options = SimulationOptions.given(options, simulate_kwargs, 'sweep')
    if not isinstance(loops, Mapping):
        raise TypeError(f"loops must be a dict of name to closed loop "
                        f"(e.g. {{'pid': systems.pid_loop()}}), got "
                        f"{type(loops).__name__}")
    variants = list(variants)
    measure = metrics if measure is None else measure
    if not callable(measure):
        raise TypeError(f"measure must be callable, got {measure!r:.60}")
    batch_size = check_count('batch_size', batch_size)
    if estimates is not None:             # refused even where no loop
        estimates = estimates_dict(estimates)   # has an adaptive law
    if measure_version is not None and not isinstance(measure_version,
                                                      str):
        raise TypeError(f"measure_version must be a string, got "
                        f"{measure_version!r:.60}")
    measure_key = None if store is None else \
        [measure_name(measure), canonical(measure, 'the measure'),
         measure_version]
    plans = [_Loop(name, loop, variants, timepts, v, estimates,
                   options, measure_key)
             for name, loop in loops.items()]
    pool = as_pool(executor)
    shipped = {} if pool.local else {p.name: _shipped(p, measure)
                                     for p in plans}
    members = [Member(p.name, index, p.keys[index],
                      getattr(variant, 'label', None),
                      storable(dict(getattr(variant, 'factors', {})),
                               f'the factors of variant {index}'),
                      storable(dict(variant), f'variant {index}'))
               for p in plans for index, variant in enumerate(variants)]
    if store is None:
        if study is not None:
            raise TypeError("study names a study in a store: give store too")
        opened = Memory()
    else:
        study_id = digest([[m.loop, m.index, m.key, m.label, m.factors]
                           for m in members])
        study = study_id[:16] if study is None else str(study)
        opened = Store(store)
    try:
        if store is not None:
            opened.register(study, study_id, members, {
                'loops': [p.name for p in plans], 'variants': len(variants),
                'measure': measure_key[0]})
        results = Dispatch(plans, variants, measure, batch_size, pool,
                           shipped, opened, study, progress).run()
    except BaseException as error:      # its error, a failure to close
        close_after(opened, error)      # attached (never in its place)
        raise
    opened.close()
    return [make_record(study, m.loop, m.index, variants[m.index],
                        results[m.key]) for m in members]
