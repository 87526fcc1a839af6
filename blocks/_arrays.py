"""Helpers for block functions that work on scalars and arrays alike."""

__all__ = ['entries']


def entries(signals):
    """The entries of a block's state or input vector, ready to unpack.

    python-control passes a 1-D array; its entries come back as Python
    floats, on which arithmetic costs about a third of what it costs on
    numpy scalars (this matters in the adaptive law, the costliest block).
    A 2-D array (signals over a time or variant axis, as the toolbox's fast
    path passes) is returned as it is, so that unpacking gives its rows.
    """
    return signals.tolist() if getattr(signals, 'ndim', 2) == 1 else signals
