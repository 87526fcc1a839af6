"""Plant variations in the physical terms an engineer thinks in.

"Payload doubled", "friction three times higher", "winding 20 % hotter"
are factors on the nominal physical quantities of the arm
(`NOMINAL_PHYSICAL`), mapped to the paper's a1..a5, b0 by
`plant_parameters`.  A `Variant` is a parameter-override dict (what
`simulate` and `sweep` take) that remembers the factors it came from.

What a run on a variant used, by name (a factor or a parameter), is
`run_values`: the variant's own value where it sets the name, else the
loop's (`loop_value`), never an assumed 1.  `systems.verify`'s table and
`systems.worst_case`'s grid read it.
"""

import itertools
import math

import numpy as np

from blocks.checks import check_nonnegative
from blocks.naming import same_value
from systems.errors import UnknownNameError
from systems.loops.parameters import NOMINAL_PHYSICAL, plant_parameters

__all__ = ['FACTORS', 'FACTOR_MEANINGS', 'Variant', 'physical_variant',
           'physical_grid', 'random_variants', 'describe', 'settings',
           'loop_value', 'run_value', 'run_values', 'same_value']

#: Significant digits of the numbers in a label: every value a search
#: rounds to 12 decimals is told apart from its neighbours, while the
#: last bits of ``np.linspace(0, 3, 11)`` (0.30000000000000004) are not
#: shown.
LABEL_DIGITS = 15

#: Names of the factors and the physical quantities each one scales.
FACTORS = {
    'payload': ('M0',),
    'friction': ('B0',),
    'resistance': ('R',),
    'inductance': ('L',),
    'torque_constant': ('Kt', 'Kb'),
}

#: What each factor scales, in words (messages name them so).
FACTOR_MEANINGS = {
    'payload': 'payload mass M0',
    'friction': 'viscous friction B0',
    'resistance': 'winding resistance R (temperature)',
    'inductance': 'armature inductance L',
    'torque_constant': 'magnet strength Kt = Kb',
}


class Variant(dict):
    """Parameter overrides (a dict) with the factors that produced them.

    Parameters
    ----------
    params : dict
        Parameter name to value: what `simulate` overrides.
    factors : dict, optional
        The names the variant was made from, with their values: factors of
        `FACTORS` (multiples of the nominal value) and parameters by name.
        By default the parameters themselves (a variant made of parameter
        overrides is described by them).
    label : str, optional
        By default `describe` of the factors: ``'nominal'`` only where
        no factor differs from nominal.

    Attributes
    ----------
    factors : dict
    label : str
        Short description, e.g. ``'payload x2, friction x3'``.
    """

    def __init__(self, params, factors=None, label=None):
        super().__init__(params)
        self.factors = dict(params if factors is None else factors)
        self.label = label if label is not None else describe(self.factors)

    def __reduce__(self):
        # Plain pickling (process pools) keeps the attributes.
        return (Variant, (dict(self), self.factors, self.label))


def _number(value):
    try:
        return f'{float(value):.{LABEL_DIGITS}g}'
    except (TypeError, ValueError):
        return str(np.asarray(value).tolist())


def describe(values, every=False):
    """A label of factor and parameter values, e.g. ``'payload x2, kp=30'``.

    Parameters
    ----------
    values : dict
        Name to value: a factor of `FACTORS` reads ``'payload x2'``, any
        other name ``'kp=30'``; numbers keep `LABEL_DIGITS` significant
        digits, so that values a search tells apart read apart.
    every : bool, optional
        Name factors at 1 too (a point of a search's box); by default
        they are left out, and no name left is ``'nominal'``.
    """
    shown = [f'{name} x{_number(value)}' if name in FACTORS
             else f'{name}={_number(value)}'
             for name, value in values.items()
             if every or name not in FACTORS or value != 1]
    return ', '.join(shown) if shown else 'nominal'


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


def settings(variant):
    """What a variant sets by name: a `Variant`'s factors, a dict's items.
    """
    factors = getattr(variant, 'factors', None)
    return dict(variant if factors is None else factors)


def _missing(value):
    return isinstance(value, float) and math.isnan(value)


def loop_value(loop, name):
    """A loop's own value of a parameter, NaN where it has none.

    As python-control merges them: an interconnect's ``params`` over
    those of its blocks, outermost first.
    """
    params = getattr(loop, 'params', None) or {}
    if name in params:
        return params[name]
    for system in getattr(loop, 'syslist', ()):
        value = loop_value(system, name)
        if not _missing(value):
            return value
    return math.nan


def run_value(loop, variant, name):
    """The value of parameter `name` in a run of `loop` on `variant`."""
    return variant[name] if name in variant else loop_value(loop, name)


def _factors_make_the_plant(loop, variant, own):
    """True where the run's plant is the one the variant's factors make
    (the factors it does not set at nominal)."""
    made = physical_variant(**{k: x for k, x in own.items() if k in FACTORS})
    used = {name: run_value(loop, variant, name) for name in made}
    return all(_missing(used[name]) or same_value(used[name], value)
               for name, value in made.items())


def run_values(loop, variant, names):
    """The value of each factor and parameter in a run of `loop` on
    `variant`: what the variant sets, else what the loop has.

    Parameters
    ----------
    loop : InterconnectedSystem
    variant : dict
        A `Variant` or plain parameter overrides.
    names : iterable of str
        Factors of `FACTORS` and parameter names.

    Returns
    -------
    dict
        Name to value: the variant's own (`settings`); for a factor it
        does not set, 1 where the run's plant is the one its other
        factors make (a `physical_variant` sets the whole plant), NaN
        where the plant is the loop's own and not nominal; for a
        parameter, the loop's value (`loop_value`: NaN where the loop
        has none).
    """
    own = settings(variant)
    nominal = None
    values = {}
    for name in names:
        if name in own:
            values[name] = own[name]
        elif name in FACTORS:
            if nominal is None:
                nominal = _factors_make_the_plant(loop, variant, own)
            values[name] = 1.0 if nominal else math.nan
        else:
            values[name] = run_value(loop, variant, name)
    return values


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
