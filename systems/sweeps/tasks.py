"""A sweep's task: runs of one loop, simulated and measured where it runs.

`run_task` is the one function that turns a task (a list of variants of
one loop, with everything they share) into outcomes, one per variant:
`Finished` (the measure's value), `Failed` (the simulation's
`DivergenceError` or `SimulationError`: a result, stored like a value),
`MeasureFailed` (the measure raised: the user's bug, nothing stored) or
`Crashed` (the simulation raised something else: a bug in a block, or the
machine; nothing stored).  It runs in the sweeping process or in a worker,
has no side effect (a task given twice, as Dask does after a worker died,
gives the same outcomes).  `simulation_route` says which route it takes,
as `systems.simulation.routes.choose` decides for `simulate`.  In a worker
(`run_shipped`) each thread unpickles its own loop, and an outcome's
error goes back as itself (`portable`: its type, message and
attributes), whatever its constructor takes.
"""

import hashlib
import pickle
import threading
import time
import traceback
from collections import OrderedDict
from typing import NamedTuple

import cloudpickle

from systems.errors import SimulationError, restore
from systems.simulation.routes import choice
from systems.simulation.simulator import batch_responses, simulate

__all__ = ['Task', 'Finished', 'Failed', 'MeasureFailed', 'Crashed',
           'run_task', 'Shipped', 'ship', 'run_shipped', 'portable',
           'received', 'simulation_route']


def simulation_route(loop, options):
    """The route that `simulate` takes for `loop` with `options` (a
    `SimulationOptions`): a `systems.simulation.routes.ChosenRoute`, whose
    ``path`` is 'compiled', 'numpy' or 'python-control' and ``method`` the
    solver ('CVODE', 'odeint', a `solve_ivp` method).

    `systems.simulation.routes.choose` makes the choice, for `simulate`,
    `simulate_batch` and here alike; a record's key holds both, since two
    solvers on one path agree only to their tolerance.
    """
    return choice.choose(loop, options.solve_ivp_method, options.path,
                         warn=False)


class Task(NamedTuple):
    """Runs of one loop that share everything but their parameters.

    ``estimates`` are the loop's (None where it takes none), ``options``
    `simulate`'s (a `SimulationOptions`); ``batch_size`` as `sweep`'s
    (None: chosen by `simulate_batch`, 1: one by one).
    """

    loop: object
    measure: object
    variants: list
    timepts: object
    v: object
    estimates: dict
    options: object
    batch_size: int = None


class Finished(NamedTuple):
    """A run that finished: its measure's value and its time [s]
    (simulating and measuring)."""

    value: object
    seconds: float


class Failed(NamedTuple):
    """A run whose simulation failed (a result): ``'Type: message'``."""

    error: str
    seconds: float


class MeasureFailed(NamedTuple):
    """The measure raised on a finished simulation (nothing is stored)."""

    error: BaseException
    traceback: str


class Crashed(NamedTuple):
    """The simulation raised an error that is no simulation's result."""

    error: BaseException
    traceback: str


def _measured(measure, response, seconds):
    """The measure's outcome; `seconds` of simulating, plus measuring."""
    start = time.perf_counter()
    try:
        value = measure(response)
        return Finished(value, seconds + time.perf_counter() - start)
    except Exception as error:              # the user's bug: reported
        return MeasureFailed(error, traceback.format_exc())


def _apart(task):
    """Each variant simulated alone (`simulate`)."""
    for params in task.variants:
        start = time.perf_counter()
        try:
            response = simulate(task.loop, task.timepts, task.v,
                                params=params, estimates=task.estimates,
                                options=task.options)
        except SimulationError as error:
            yield Failed(f"{type(error).__name__}: {error}",
                         time.perf_counter() - start)
        except Exception as error:
            yield Crashed(error, traceback.format_exc())
        else:
            yield _measured(task.measure, response,
                            time.perf_counter() - start)


def run_task(task):
    """Simulate and measure the variants of a task; one outcome each.

    Several variants are integrated together (`batch_responses`, as
    `simulate_batch`) unless the task's batch size is 1 or the path is
    python-control's, each response measured as it comes and let go; a
    batch that raises an error that is no variant's result is run again
    one by one from the variant it failed on, so that each variant gets
    its own outcome.  A variant's time is its share of the batch's
    simulating (the numpy path integrates a batch at once), plus its
    measuring.
    """
    apart = task.batch_size == 1 or len(task.variants) == 1 or \
        task.options.path == 'python-control'
    if apart:
        return list(_apart(task))
    simulating, outcomes = 0.0, []
    start = time.perf_counter()
    try:
        results = batch_responses(
            task.loop, task.timepts, task.v, task.variants,
            estimates=task.estimates, batch_size=task.batch_size,
            options=task.options)
        for result in results:
            simulating += time.perf_counter() - start
            outcomes.append(_outcome(task.measure, result))
            start = time.perf_counter()
    except Exception:
        rest = task._replace(variants=task.variants[len(outcomes):])
        return _timed(outcomes, simulating) + list(_apart(rest))
    return _timed(outcomes, simulating)


def _timed(outcomes, simulating):
    """The outcomes of a batch, each with its share of `simulating`."""
    share = simulating / max(len(outcomes), 1)
    return [outcome._replace(seconds=share + outcome.seconds)
            if isinstance(outcome, Finished | Failed) else outcome
            for outcome in outcomes]


def _outcome(measure, result):
    """The outcome of one result of a batch, its measuring timed."""
    if isinstance(result, SimulationError):
        return Failed(f"{type(result).__name__}: {result}", 0.0)
    if isinstance(result, Exception):
        return Crashed(result, ''.join(traceback.format_exception(result)))
    return _measured(measure, result, 0.0)


class Shipped(NamedTuple):
    """A task for a worker: loop and measure cloudpickled once per sweep.

    python-control's interconnected systems hold closures that the
    standard pickle (what process pools use) refuses.
    """

    digest: str
    payload: bytes
    task: Task


def ship(loop, measure):
    """``(digest, payload)`` of a loop and measure, for `Shipped`."""
    payload = cloudpickle.dumps((loop, measure))
    return hashlib.sha256(payload).hexdigest(), payload


#: Per thread of a worker, the loops and measures it has unpickled, by
#: digest (few: a sweep has a loop or two).  Each thread its own: a
#: python-control system holds the parameters of the run it simulates
#: (``_current_params``), so that two threads simulating one loop object
#: (a thread pool, a Dask worker of several threads) would run with each
#: other's parameters.
_LOCAL = threading.local()
_KEEP = 8


def _unpickled():
    cache = getattr(_LOCAL, 'unpickled', None)
    if cache is None:
        cache = _LOCAL.unpickled = OrderedDict()
    return cache


def run_shipped(shipped):
    """`run_task` in a worker, its loop unpickled once per worker thread.

    It raises nothing of its own: a loop or measure that cannot be
    unpickled there (a module the worker cannot import, say) is each
    run's `Crashed` outcome, so that whatever a future of it raises is
    the executor's own failure (a worker lost, a pool broken).
    """
    cache = _unpickled()
    pair = cache.pop(shipped.digest, None)
    if pair is None:
        try:
            pair = pickle.loads(shipped.payload)
        except Exception as error:
            crashed = Crashed(error, traceback.format_exc())
            return [_sendable(crashed)] * len(shipped.task.variants)
    cache[shipped.digest] = pair
    while len(cache) > _KEEP:
        cache.popitem(last=False)
    loop, measure = pair
    outcomes = run_task(shipped.task._replace(loop=loop, measure=measure))
    return [_sendable(outcome) for outcome in outcomes]


def _sendable(outcome):
    """An outcome whose error reaches the caller as itself (`portable`)."""
    if not isinstance(outcome, MeasureFailed | Crashed):
        return outcome
    return outcome._replace(error=portable(outcome.error))


class _Portable:
    """An error that pickles by its class, arguments and attributes
    (cloudpickled: a class defined in a notebook travels too), and
    unpickles as that error (`systems.errors.restore`); not pickled (a
    thread pool's), `received` gives the error itself."""

    def __init__(self, payload, error):
        self.payload, self.error = payload, error

    def __reduce__(self):
        return _unpacked, (self.payload,)


def received(error):
    """An outcome's error as the sweeping process raises it: `portable`'s
    stand-in, where no pickling made it the error again, as the error."""
    return error.error if isinstance(error, _Portable) else error


def _unpacked(payload):
    return restore(*pickle.loads(payload))


def _picklable(state):
    """The attributes of an error that cloudpickle can send."""
    kept = {}
    for name, value in state.items():
        try:
            cloudpickle.dumps(value)
        except Exception:
            continue
        kept[name] = value
    return kept


def portable(error):
    """`error`, or a stand-in that unpickles as it: the same type, message
    and attributes.

    The standard pickle rebuilds an exception by calling its class with
    its ``args``, which fails (or changes the message) where the
    constructor takes other arguments; such an error travels as its class,
    ``args`` and attributes instead (attributes that cannot be pickled
    left out).  Only an error whose class itself cannot be sent becomes a
    RuntimeError naming it.
    """
    try:
        back = pickle.loads(pickle.dumps(error))
        if type(back) is type(error) and str(back) == str(error):
            return error
    except Exception:
        pass
    try:
        payload = cloudpickle.dumps(
            (type(error), error.args, _picklable(vars(error))))
        _unpacked(payload)
        return _Portable(payload, error)
    except Exception:
        return RuntimeError(f"{type(error).__module__}."
                            f"{type(error).__qualname__}: {error}")
