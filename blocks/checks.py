"""Validation of block parameters, shared by every factory.

python-control accepts any value for a parameter and fails, if at all,
deep inside the solver.  These helpers fail at construction instead, with
a message that names the parameter and says what is allowed.
"""

import numpy as np

__all__ = ['check_real', 'check_finite', 'check_limit', 'check_positive',
           'check_nonnegative', 'check_nonzero', 'check_sign',
           'positive_params', 'gain_matrix']


def check_real(name, value):
    """Return `value` as a float, or raise TypeError if it is not real."""
    if isinstance(value, str | bytes | complex | np.complexfloating):
        raise TypeError(
            f"parameter '{name}' must be a real number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise TypeError(
            f"parameter '{name}' must be a real number, got {value!r}"
        ) from None


def check_finite(name, value):
    """Return `value` as a float, or raise if it is not a finite real."""
    number = check_real(name, value)
    if not np.isfinite(number):
        raise ValueError(f"parameter '{name}' must be finite, got {value!r}")
    return number


def check_positive(name, value):
    """Return `value` as a float, or raise if it is not finite and > 0."""
    number = check_finite(name, value)
    if number <= 0:
        raise ValueError(
            f"parameter '{name}' must be positive, got {value!r}")
    return number


def check_limit(name, value):
    """Return a limit as a float: positive, with +inf meaning no limit."""
    if np.isposinf(check_real(name, value)):
        return np.inf
    return check_positive(name, value)


def check_nonnegative(name, value):
    """Return `value` as a float, or raise if it is not finite and >= 0."""
    number = check_finite(name, value)
    if number < 0:
        raise ValueError(
            f"parameter '{name}' must be nonnegative, got {value!r}")
    return number


def check_nonzero(name, value, why=''):
    """Return `value` as a float, or raise if it is not finite and nonzero."""
    number = check_finite(name, value)
    if number == 0:
        raise ValueError(f"parameter '{name}' must be nonzero{why}")
    return number


def positive_params(**values):
    """Check that every keyword value is positive; return them as a dict."""
    return {name: check_positive(name, value)
            for name, value in values.items()}


def check_sign(name, value):
    """Return `value` as +1.0 or -1.0, or raise if it is anything else."""
    number = check_finite(name, value)
    if number not in (1.0, -1.0):
        raise ValueError(f"parameter '{name}' must be +1 or -1, got {value!r}")
    return number


def gain_matrix(Gamma, size=3, name='Gamma', check=True):
    """Return an adaptation gain as a symmetric positive definite matrix.

    Parameters
    ----------
    Gamma : float, array_like of shape (size,) or (size, size)
        A scalar means ``Gamma * I``, a vector a diagonal matrix.
    size : int
        Number of adapted parameters.
    name : str
        Parameter name used in error messages.
    check : bool
        Check finiteness, symmetry and definiteness (skip on a hot path
        where the value was checked at construction).

    Returns
    -------
    ndarray of shape (size, size)
    """
    try:
        G = np.asarray(Gamma, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"parameter '{name}' must be numeric, got {Gamma!r}") from None
    if G.ndim == 0:
        G = G * np.eye(size)
    elif G.shape == (size,):
        G = np.diag(G)
    elif G.shape != (size, size):
        raise ValueError(
            f"parameter '{name}' must be a scalar, a {size}-vector or a "
            f"{size}x{size} matrix, got shape {G.shape}")
    if not check:
        return G
    if not np.all(np.isfinite(G)):
        raise ValueError(f"parameter '{name}' must be finite, got {Gamma!r}")
    if not np.allclose(G, G.T):
        raise ValueError(f"parameter '{name}' must be symmetric")
    if np.linalg.eigvalsh(G).min() <= 0:
        raise ValueError(f"parameter '{name}' must be positive definite")
    return G
