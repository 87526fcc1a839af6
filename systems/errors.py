"""Errors raised by the toolbox where python-control would stay silent.

Every error keeps its attributes through pickling (a sweep's worker
process hands its failures back to the caller): `_Attributes` rebuilds
an error from its arguments and attributes, not by calling its
constructor again.
"""

import difflib

__all__ = ['UnknownNameError', 'SimulationError', 'DivergenceError',
           'AlgebraicLoopError', 'FeedthroughError', 'SignalError',
           'closest_names']


def _restore(cls, args, state):
    error = cls.__new__(cls, *args)
    error.args = args
    error.__dict__.update(state)
    return error


class _Attributes:
    """Pickles an exception with its attributes (see the module notes)."""

    def __reduce__(self):
        return _restore, (type(self), self.args, dict(self.__dict__))


def closest_names(name, valid, count=3):
    """The valid names closest to `name`, best first (possibly none).

    A name with the same words in another order (``kp_pid`` for
    ``pid_kp``) comes first, then `difflib`'s closest matches, letter case
    ignored.
    """
    valid = sorted(valid)
    words = sorted(str(name).lower().split('_'))
    reordered = [v for v in valid if v != name
                 and sorted(v.lower().split('_')) == words]
    lowered = {v.lower(): v for v in valid}
    similar = [lowered[v] for v in difflib.get_close_matches(
        str(name).lower(), list(lowered), n=count, cutoff=0.6)]
    return list(dict.fromkeys(reordered + similar))[:count]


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
        fast path.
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
