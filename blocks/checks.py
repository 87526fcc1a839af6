"""Validation of block parameters, shared by every factory.

python-control accepts any value for a parameter and fails, if at all,
deep inside the solver.  These helpers fail at construction instead, with
a message that names the parameter and says what is allowed.
"""

import numpy as np

__all__ = ['check_real', 'check_finite', 'check_limit', 'check_positive',
           'check_nonnegative', 'check_nonzero', 'check_sign', 'check_b0',
           'check_gain_matrix', 'check_any',
           'gain_matrix', 'apply_gain', 'apply_rules', 'with_rules',
           'with_bounds',
           'check_params']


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


def with_rules(block, rules):
    """Attach the parameter rules to a block, so overrides are checked too.

    python-control passes any value given at simulation time straight to
    the update and output functions; `check_params` applies the same rules
    as the factory did.
    """
    block.param_rules = dict(rules)
    return block


def with_bounds(block, bounds):
    """Attach the magnitudes past which a block's states are meaningless.

    A simulation whose state passes such a bound has diverged (see
    `systems.simulate`); the bounds are far beyond any physical operation,
    so that they never stop a meaningful run.
    """
    block.state_bounds = dict(bounds)
    return block


def check_params(block, params):
    """Check the overrides in `params` that `block` has, by its rules.

    Names the block does not have are ignored here (another block of the
    loop may have them); parameters without a rule must be finite.
    """
    rules = getattr(block, 'param_rules', {})
    for name in set(params) & set(block.params):
        rules.get(name, check_any)(name, params[name])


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


def apply_gain(Gamma, vector):
    """``gain_matrix(Gamma) @ vector`` without building the matrix.

    Parameters
    ----------
    Gamma : float or array_like of shape (n,) or (n, n)
        A gain in any form `gain_matrix` accepts (checked before).  A 1-D
        array of another length than n is one scalar gain per column of
        the entries (variants integrated together, each with its own).
    vector : sequence of n scalars or n arrays of one shape
        The entries; arrays broadcast (a time or variant axis).

    Returns
    -------
    list of n scalars or arrays
    """
    n = len(vector)
    if isinstance(Gamma, float | int) or np.ndim(Gamma) == 0 or (
            np.ndim(Gamma) == 1 and np.shape(Gamma) != (n,)):
        return [Gamma * entry for entry in vector]  # common and cheapest
    G = gain_matrix(Gamma, size=n, check=False)
    return [sum(G[row, col] * entry for col, entry in enumerate(vector))
            for row in range(n)]
