"""Errors raised by the toolbox where python-control would stay silent."""

__all__ = ['UnknownNameError', 'SimulationError', 'DivergenceError',
           'AlgebraicLoopError', 'FeedthroughError']


class UnknownNameError(KeyError):
    """A name that the receiver does not know; the message lists valid ones.

    Raised where python-control would silently ignore the name.
    """

    def __init__(self, what, unknown, valid):
        self.unknown = list(unknown)
        self.message = (
            f"unknown {what} {', '.join(map(repr, self.unknown))}; "
            f"valid names are: {', '.join(sorted(valid))}")
        super().__init__(self.message)

    def __str__(self):
        return self.message


class SimulationError(RuntimeError):
    """A simulation that could not be completed; the message says why."""


class DivergenceError(SimulationError):
    """A simulation whose states ran past physically meaningful bounds,
    became non-finite, or stopped advancing in time."""


class AlgebraicLoopError(SimulationError):
    """Signals of a loop that have no consistent values at an instant.

    A cycle of direct-feedthrough paths whose fixed-point sweeps (as
    python-control evaluates it) do not settle.

    Attributes
    ----------
    blocks : list of str
        Names of the blocks of the cycle.
    """

    def __init__(self, message, blocks=()):
        super().__init__(message)
        self.blocks = list(blocks)


class FeedthroughError(ValueError):
    """A block declared without feedthrough whose outputs read its inputs.

    Attributes
    ----------
    block : str
        The block's name.
    """

    def __init__(self, message, block):
        super().__init__(message)
        self.block = block
