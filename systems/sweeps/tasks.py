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
as `systems.simulation.routes.choose` decides for `simulate`.
"""

import hashlib
import pickle
import time
import traceback
from collections import OrderedDict
from typing import NamedTuple

import cloudpickle

from systems.errors import SimulationError
from systems.simulation.routes import choice
from systems.simulation.simulator import simulate, simulate_batch

__all__ = ['Task', 'Finished', 'Failed', 'MeasureFailed', 'Crashed',
           'run_task', 'Shipped', 'ship', 'run_shipped', 'simulation_route']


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

    Several variants are integrated together (`simulate_batch`) unless
    the task's batch size is 1 or the path is python-control's; a batch
    that raises an error that is no variant's result is run again one by
    one, so that each variant gets its own outcome.
    """
    apart = task.batch_size == 1 or len(task.variants) == 1 or \
        task.options.path == 'python-control'
    if apart:
        return list(_apart(task))
    start = time.perf_counter()
    try:
        results = simulate_batch(
            task.loop, task.timepts, task.v, task.variants,
            estimates=task.estimates, batch_size=task.batch_size,
            return_exceptions=True, options=task.options)
    except Exception:
        return list(_apart(task))
    seconds = (time.perf_counter() - start) / len(task.variants)
    outcomes = []
    for result in results:
        if isinstance(result, SimulationError):
            outcomes.append(Failed(f"{type(result).__name__}: {result}",
                                   seconds))
        elif isinstance(result, Exception):
            outcomes.append(Crashed(result, ''.join(
                traceback.format_exception(result))))
        else:
            outcomes.append(_measured(task.measure, result, seconds))
    return outcomes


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


#: Loops and measures a worker has unpickled, by digest (few: a sweep
#: has a loop or two).
_UNPICKLED = OrderedDict()
_KEEP = 8


def run_shipped(shipped):
    """`run_task` in a worker, its loop unpickled once per worker."""
    pair = _UNPICKLED.pop(shipped.digest, None)
    if pair is None:
        pair = pickle.loads(shipped.payload)
    _UNPICKLED[shipped.digest] = pair
    while len(_UNPICKLED) > _KEEP:
        _UNPICKLED.popitem(last=False)
    loop, measure = pair
    outcomes = run_task(shipped.task._replace(loop=loop, measure=measure))
    return [_sendable(outcome) for outcome in outcomes]


def _sendable(outcome):
    """An outcome whose error survives the way back to the caller.

    An exception that does not unpickle (a constructor with other
    arguments, say) would fail the whole task there; it is sent as a
    RuntimeError with its type and message instead.
    """
    if not isinstance(outcome, MeasureFailed | Crashed):
        return outcome
    try:
        pickle.loads(pickle.dumps(outcome.error))
    except Exception:
        error = outcome.error
        return outcome._replace(error=RuntimeError(
            f"{type(error).__module__}.{type(error).__qualname__}: {error}"))
    return outcome
