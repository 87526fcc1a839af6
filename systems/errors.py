"""Errors raised by the toolbox where python-control would stay silent."""

__all__ = ['UnknownNameError', 'SimulationError', 'DivergenceError']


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
