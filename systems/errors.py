"""Every public error of the toolbox, in one place.

Errors raised where python-control would stay silent (an unknown name, a
run that diverges, an algebraic loop, a signal that nothing drives), the
one error of a simulation route that does not apply to a loop
(`RouteNotApplicableError`, with `KernelCompileError` where numba refuses
a block's kernel), and the errors of sweeps and their stores.

Every error keeps its attributes through pickling (a sweep's worker
process hands its failures back to the caller): `_Attributes` rebuilds
an error from its arguments and attributes (`restore`), not by calling
its constructor again.
"""

import difflib
from typing import NamedTuple

import blocks

__all__ = ['UnknownNameError', 'SimulationError', 'DivergenceError',
           'AlgebraicLoopError', 'FeedthroughError', 'SignalError',
           'RouteNotApplicableError', 'KernelCompileError',
           'KernelReturnCompileError', 'ScalarKernelError',
           'IncompleteSweepError', 'StoppedSweep',
           'MeasureError', 'StoreError', 'FingerprintError',
           'closest_names', 'restore']


def restore(cls, args, state):
    """An exception of class `cls` with `args` and attributes `state`,
    made without calling its constructor (which may take other
    arguments): the error as it was, unpickled."""
    error = cls.__new__(cls, *args)
    error.args = args
    error.__dict__.update(state)
    return error


class _Attributes:
    """Pickles an exception with its attributes (see the module notes)."""

    def __reduce__(self):
        return restore, (type(self), self.args, dict(self.__dict__))


def closest_names(name, valid, count=3):
    """The valid names closest to `name`, best first (possibly none).

    A name with the same words in another order (``kp_pid`` for
    ``pid_kp``) comes first, then `difflib`'s closest matches in their
    letter case (``Kp`` for ``Kpp``, where a loop has both ``Kp`` and
    ``kp``), then its closest matches with letter case ignored (``LSODA``
    for ``lsoda``).
    """
    valid = sorted(set(valid))
    text = str(name)
    words = sorted(text.lower().split('_'))
    reordered = [v for v in valid if v != text
                 and sorted(v.lower().split('_')) == words]
    same_case = difflib.get_close_matches(text, valid, n=count, cutoff=0.6)
    lowered = {}
    for v in valid:
        lowered.setdefault(v.lower(), []).append(v)
    any_case = [v for low in difflib.get_close_matches(
        text.lower(), list(lowered), n=count, cutoff=0.6)
        for v in lowered[low]]
    return list(dict.fromkeys(reordered + same_case + any_case))[:count]


class UnknownNameError(_Attributes, KeyError):
    """A name that the receiver does not know; the message lists valid ones.

    Raised where python-control would silently ignore the name.  The
    message suggests the closest valid names (`closest_names`).

    Attributes
    ----------
    unknown : list of str
        The names not known.
    """

    def __init__(self, what, unknown, valid):
        self.unknown = list(unknown)
        suggestions = []
        for name in self.unknown:
            close = closest_names(name, valid)
            if close:
                suggestions.append(
                    f"{name!r}: did you mean {' or '.join(map(repr, close))}?")
        hint = f" ({'; '.join(suggestions)})" if suggestions else ''
        self.message = (
            f"unknown {what} {', '.join(map(repr, self.unknown))}{hint}; "
            f"valid names are: {', '.join(sorted(valid))}")
        super().__init__(self.message)

    def __str__(self):
        return self.message


class SimulationError(_Attributes, RuntimeError):
    """A simulation that could not be completed; the message says why.

    Attributes
    ----------
    causes : tuple of str
        The likely causes in the loop that was simulated (read from its
        blocks' declarations), appended to the message.  `systems.simulate`
        sets them on every error it raises, also on one raised by the
        numpy path.
    """

    def __init__(self, message, *, causes=()):
        super().__init__(message)
        self.causes = tuple(causes)

    def __str__(self):
        message = super().__str__()
        causes = getattr(self, 'causes', ())
        if not causes:
            return message
        stop = '' if message.endswith(('.', '!', '?')) else '.'
        return f"{message}{stop} Likely causes: {'; '.join(causes)}."


class DivergenceError(SimulationError):
    """A simulation whose states ran past physically meaningful bounds,
    became non-finite, or stopped advancing in time.

    Attributes
    ----------
    time : float or None
        Simulated time at which the run was stopped [s].
    steps : int or None
        Solver steps taken until then.
    """

    def __init__(self, message, *, causes=(), time=None, steps=None):
        super().__init__(message, causes=causes)
        self.time, self.steps = time, steps


class AlgebraicLoopError(SimulationError):
    """Signals of a loop that have no consistent values at an instant.

    A cycle of direct-feedthrough paths whose fixed-point sweeps (as
    python-control evaluates it) do not settle.

    Attributes
    ----------
    blocks : list of str
        Names of the blocks of the cycle.
    """

    def __init__(self, message, blocks=(), *, causes=()):
        super().__init__(message, causes=causes)
        self.blocks = list(blocks)


class FeedthroughError(_Attributes, ValueError):
    """A block declared without feedthrough whose outputs read its inputs.

    Attributes
    ----------
    block : str
        The block's name.
    """

    def __init__(self, message, block):
        super().__init__(message)
        self.block = block


class SignalError(_Attributes, ValueError):
    """A loop's signal that no block produces, or that two blocks produce.

    python-control only warns of an input that nothing drives (it reads
    zero) and adds two outputs of the same name, silently.

    Attributes
    ----------
    signal : str
        The signal's name.
    block : str
        The block that reads or outputs it.
    measured : tuple of str
        The signals a controller may read (`systems.MEASURED_SIGNALS`).
    """

    def __init__(self, message, signal, block, measured=()):
        super().__init__(message)
        self.signal, self.block = signal, block
        self.measured = tuple(measured)


class RouteNotApplicableError(Exception):
    """A simulation route does not apply to a loop; `reason` says why.

    Raised by a route's ``prepare`` (`systems.simulation.routes`): the
    compiled path where a block has no kernel, the diagram a cycle or the
    path is unavailable here; the numpy path where the loop is not an
    interconnection of continuous-time blocks.  ``simulate(path='auto')``
    then takes the next route; a route insisted on raises `ValueError`
    naming the reason.

    Attributes
    ----------
    reason : str
    """

    def __init__(self, reason):
        super().__init__(reason)
        self.reason = reason


class KernelCompileError(RouteNotApplicableError, blocks.KernelError):
    """numba refused a block's kernel (`systems.simulation.compiled.failures`).

    Attributes
    ----------
    block, function : str
        The block and its kernel function (None where numba refused the
        loop and no kernel alone).
    reason : str
        numba's reason in a line (for display: its wording varies).
    remedy : str
        The way out.

    With ``path='auto'`` the loop runs on the numpy path instead, with a
    warning naming the block.
    """

    def __init__(self, block, function, reason, remedy):
        blocks.KernelError.__init__(self, block, function, reason, remedy)


class KernelReturnCompileError(KernelCompileError, blocks.KernelReturnError):
    """A kernel returns a tuple of another length than its block has
    outputs or states: on the compiled path numba refuses it, on the
    others `blocks.KernelReturnError` is raised (this error is both)."""


class ScalarKernelError(blocks.KernelError):
    """A block's kernel calls a function of one Python number (``math``'s),
    which the numpy path cannot run: it evaluates kernels on arrays (a
    solution's time points, a batch's variants, a Jacobian's columns).

    Raised when the numpy path is built for the loop, before any step,
    naming the block, the kernel function and what it calls
    (`systems.simulation.numpy_path.scalar_calls`).  The compiled path
    (numba compiles ``math``) and python-control's route (which calls a
    kernel on floats) run such a kernel; numpy's functions (``np.sin``)
    run on every path.

    Attributes
    ----------
    block, function, reason, remedy : str
        As `blocks.KernelError`.
    calls : tuple of str
        What it calls, e.g. ``('math.sin',)``.
    """

    def __init__(self, block, function, calls):
        self.calls = tuple(calls)
        numpy = ', '.join(f"np.{c.rpartition('.')[2]}" for c in self.calls)
        super().__init__(
            block, function,
            f"calls {', '.join(self.calls)}, which takes one Python number, "
            "not the arrays the numpy path evaluates kernels on",
            f"use numpy's {numpy} (it runs on every path), or keep it and "
            "simulate on the compiled path or python-control's "
            "(path='compiled' or path='python-control'), which run it")

    def __reduce__(self):
        return type(self), (self.block, self.function, self.calls)


class StoppedSweep(NamedTuple):
    """What a sweep had done when an error raised in a run stopped it.

    `systems.sweep` raises the error of a run (a simulation's error that
    is no result, a measure's error) as it is, its own type and message,
    with this as its ``stopped_sweep`` attribute and the same in a note.

    Attributes
    ----------
    finished, total, records
        As `IncompleteSweepError` holds them.
    loop : str
        The loop of the run that raised.
    index : int
        Its variant.
    where : str
        Where the finished runs are, and how to resume.
    remote_traceback : str or None
        The traceback where it raised, in a worker (None: here, in the
        error's own traceback).
    """

    finished: int
    total: int
    records: list
    loop: str
    index: int
    where: str
    remote_traceback: str = None


class IncompleteSweepError(_Attributes, RuntimeError):
    """A sweep stopped before all its runs finished; none finished is lost.

    The sweep's own verdict: its executor failed (a killed pool worker, a
    failing submit) or its store could not be written, the error that
    stopped it its ``__cause__``.  An error a run raised (a block's bug,
    the measure's) is raised as itself, with a `StoppedSweep`.

    Attributes
    ----------
    finished, total : int
        Runs finished (stored, with a store) and runs of the sweep.
    records : list of dict
        The finished runs' records, in the sweep's order.
    close_error : Exception or None
        The store's failure to close after the sweep stopped (a full
        disk, say), also in the error's notes; this error is raised all
        the same.
    """

    close_error = None

    def __init__(self, message, finished, total, records):
        super().__init__(message)
        self.finished, self.total, self.records = finished, total, records


class MeasureError(IncompleteSweepError):
    """The measure gave a value a store cannot hold.

    Nothing is stored for that run.  Attributes as `IncompleteSweepError`,
    and ``measure`` (its qualified name), ``loop`` and ``index`` (the
    run), ``value`` (what it returned).  A measure that raises stops the
    sweep with its own error (`StoppedSweep`).
    """


class StoreError(ValueError):
    """A file that cannot serve as a sweep's store; the message says why."""


class FingerprintError(TypeError):
    """A value that cannot be part of a record's key.

    The message names where the value sits; a sweep of it runs without a
    store (``store=None``).  See `systems.sweeps.fingerprint`.
    """
