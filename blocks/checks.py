"""Validation of block parameters, shared by every factory.

python-control accepts any value for a parameter and fails, if at all,
deep inside the solver.  These helpers fail at construction instead, with
a message that names the parameter and says what is allowed.
"""

import numpy as np

__all__ = ['check_real', 'check_finite', 'check_limit', 'check_positive',
           'check_nonnegative', 'check_nonzero', 'check_sign', 'check_flag',
           'check_b0', 'check_gain_matrix', 'check_any', 'gain_matrix',
           'apply_rules']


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


def check_b0(name, value):
    """The input gain b0: finite and nonzero (else the current is idle)."""
    return check_nonzero(name, value, ': the current would not move the arm')


def check_gain_matrix(name, value):
    """An adaptation gain, see `gain_matrix`: a scalar stays a scalar.

    A scalar gain is kept as a float (`apply_gain` then needs three
    products, not nine); a vector or matrix becomes the checked matrix.
    """
    G = gain_matrix(value, name=name)
    return float(G[0, 0]) if np.ndim(value) == 0 else G


def check_any(name, value):
    """The rule for a parameter without one: numbers must be finite."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return value                   # not numeric: the block's business
    if not np.all(np.isfinite(array)):
        raise ValueError(f"parameter '{name}' must be finite, got {value!r}")
    return value


def apply_rules(rules, **values):
    """Check each keyword value by its rule; return the checked dict."""
    return {name: rules[name](name, value) for name, value in values.items()}


def check_flag(name, value):
    """Return a switch as 1.0 (on) or 0.0 (off): True, False, 1 or 0."""
    number = check_finite(name, value)
    if number not in (0.0, 1.0):
        raise ValueError(f"parameter '{name}' must be True/1 or False/0, "
                         f"got {value!r}")
    return number


def check_sign(name, value):
    """Return `value` as +1.0 or -1.0, or raise if it is anything else."""
    number = check_finite(name, value)
    if number not in (1.0, -1.0):
        raise ValueError(f"parameter '{name}' must be +1 or -1, got {value!r}")
    return number


def gain_matrix(Gamma, size=3, name='Gamma', check=True):
    """Return an adaptation gain as a symmetric positive definite matrix.

    The Lyapunov identity of the adaptive law needs the symmetry
    (clarification A of docs/derivation.md).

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
        raw = np.asarray(Gamma)
        # float() would drop a complex matrix's imaginary part (a warning)
        G = None if raw.dtype.kind == 'c' else raw.astype(float)
    except (TypeError, ValueError):
        raise TypeError(
            f"parameter '{name}' must be numeric, got {Gamma!r}") from None
    if G is None:
        raise TypeError(f"parameter '{name}' must be real, got complex "
                        f"values {Gamma!r}")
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
