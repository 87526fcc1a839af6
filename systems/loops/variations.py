"""Plant variations in the physical terms an engineer thinks in.

"Payload doubled", "friction three times higher", "winding 20 % hotter"
are factors on the nominal physical quantities of the arm
(`NOMINAL_PHYSICAL`), mapped to the paper's a1..a5, b0 by
`plant_parameters`.  A `Variant` is a parameter-override dict (what
`simulate` and `sweep` take) that remembers the factors it came from.
"""

import itertools

import numpy as np

from blocks.checks import check_nonnegative
from systems.errors import UnknownNameError
from systems.loops.parameters import NOMINAL_PHYSICAL, plant_parameters

__all__ = ['FACTORS', 'Variant', 'physical_variant', 'physical_grid',
           'random_variants']

#: Names of the factors and the physical quantities each one scales.
FACTORS = {
    'payload': ('M0',),              # payload mass
    'friction': ('B0',),             # viscous friction
    'resistance': ('R',),            # winding resistance (temperature)
    'inductance': ('L',),            # armature inductance
    'torque_constant': ('Kt', 'Kb'),  # magnet strength: Kt = Kb in SI
}


class Variant(dict):
    """Parameter overrides (a dict) with the factors that produced them.

    Attributes
    ----------
    factors : dict
        Factor name to multiple of the nominal value.
    label : str
        Short description, e.g. ``'payload x2, friction x3'``.
    """

    def __init__(self, params, factors=None, label=None):
        super().__init__(params)
        self.factors = dict(factors or {})
        self.label = label if label is not None else _label(self.factors)

    def __reduce__(self):
        # Plain pickling (process pools) keeps the attributes.
        return (Variant, (dict(self), self.factors, self.label))


def _label(factors):
    changed = [f"{name} x{value:g}" for name, value in factors.items()
               if value != 1]
    return ', '.join(changed) if changed else 'nominal'


def physical_variant(**factors):
    """Plant parameters for factors on the nominal physical quantities.

    Parameters
    ----------
    **factors : float
        Any of `FACTORS`, as multiples of the nominal value (>= 0; 0
        removes the payload or the friction), e.g.
        ``physical_variant(payload=2, friction=3, resistance=1.2)``.

    Returns
    -------
    Variant
        ``a1, a2, b0, a3, a4, a5`` of the varied arm.
    """
    unknown = sorted(set(factors) - set(FACTORS))
    if unknown:
        raise UnknownNameError('variation factor', unknown, FACTORS)
    physical = {}
    for name, factor in factors.items():
        factor = check_nonnegative(name, factor)
        for quantity in FACTORS[name]:
            physical[quantity] = factor * NOMINAL_PHYSICAL[quantity]
    return Variant(plant_parameters(**physical), factors)


def physical_grid(**levels):
    """Every combination of the given factor levels (a full grid).

    Parameters
    ----------
    **levels : sequence of float
        Levels of each factor, e.g. ``payload=[0, 1, 3], friction=[0.5, 5]``.

    Returns
    -------
    list of Variant
        In row-major order of the keyword arguments.
    """
    names = list(levels)
    return [physical_variant(**dict(zip(names, combination, strict=True)))
            for combination in itertools.product(*levels.values())]


def _check_range(name, bounds):
    """A factor's range: two finite real numbers, 0 <= low <= high."""
    try:
        low, high = (float(bound) for bound in bounds)
    except (TypeError, ValueError):
        raise TypeError(f"range of '{name}' must be two numbers (low, "
                        f"high), got {bounds!r}") from None
    if not (np.isfinite(low) and np.isfinite(high) and 0 <= low <= high):
        raise ValueError(f"range of '{name}' must be finite with 0 <= low "
                         f"<= high, got {bounds!r}")


def random_variants(n, *, seed=0, **ranges):
    """Seeded random variants, each factor uniform over its range.

    Parameters
    ----------
    n : int
        Number of variants.
    seed : int, optional
        Seed of `numpy.random.default_rng`: the same seed gives the same
        variants.
    **ranges : (float, float)
        Lower and upper multiple of each factor, e.g. ``payload=(0, 3)``.

    Returns
    -------
    list of Variant

    Raises
    ------
    UnknownNameError
        For a factor not in `FACTORS`.
    TypeError, ValueError
        For a range that is not two finite numbers with
        ``0 <= low <= high`` (naming the factor), or a bad `n`.
    """
    if int(n) != n or n < 0:
        raise ValueError(f"n must be a nonnegative integer, got {n!r}")
    unknown = sorted(set(ranges) - set(FACTORS))
    if unknown:
        raise UnknownNameError('variation factor', unknown, FACTORS)
    for name, bounds in ranges.items():
        _check_range(name, bounds)
    rng = np.random.default_rng(seed)
    return [physical_variant(**{name: rng.uniform(*bounds)
                                for name, bounds in ranges.items()})
            for _ in range(int(n))]
