"""The box of a worst-plant search: its bounds, its plants, the grid in it.

A point of the box is a `Variant` of factor and parameter values
(`box_variant`).  The search compares with the grid as given
(`grid_start`): a grid variant's point holds, for each searched name the
variant does not set, the loop's own value (a factor: nominal, 1), and a
variant the box cannot hold (a value outside the bounds, or a factor or
parameter the box does not search, set otherwise than the box's plant
has it) is refused before any run, naming it, never dropped.
"""

import math
from collections.abc import Mapping

import numpy as np

import blocks
from systems.errors import UnknownNameError
from systems.loops.variations import (
    FACTOR_MEANINGS,
    FACTORS,
    Variant,
    describe,
    loop_value,
    physical_variant,
    run_value,
    same_value,
    settings,
)
from systems.requirements.cases import label

__all__ = ['box_variant', 'check_bounds', 'check_names', 'grid_start']

#: Grid variants the message of a refused grid names, at most.
_NAMED = 5


def box_variant(values):
    """A `Variant` from factor values (`FACTORS`) and parameter values.

    Parameters
    ----------
    values : dict
        Name to value: names in `systems.FACTORS` are multiples of the
        nominal physical quantities (the variant then sets the whole
        plant, the factors not given nominal), any other name a parameter
        override (the plant stays the loop's where no factor is given).

    Returns
    -------
    Variant
        Labelled by every value (`systems.loops.variations.describe`).
    """
    values = {k: float(x) for k, x in values.items()}
    factors = {k: x for k, x in values.items() if k in FACTORS}
    others = {k: x for k, x in values.items() if k not in FACTORS}
    plant = physical_variant(**factors) if factors else {}
    return Variant({**plant, **others}, values,
                   describe(values, every=True))


def check_bounds(bounds):
    """The bounds as ``{name: (low, high)}`` of floats.

    Raises
    ------
    TypeError
        For bounds that are not a dict of pairs of numbers.
    ValueError
        For a pair that is not finite with ``low < high``, or a factor's
        below 0, naming it.
    """
    if not isinstance(bounds, Mapping) or not bounds:
        raise TypeError("bounds must be a dict of name to (low, high), "
                        "e.g. {'payload': (0, 3)}")
    checked = {}
    for name, pair in bounds.items():
        try:
            low, high = (float(x) for x in pair)
        except (TypeError, ValueError):
            raise TypeError(f"bounds of '{name}' must be two numbers, got "
                            f"{pair!r}") from None
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f"bounds of '{name}' must be finite with low "
                             f"< high, got {pair!r}")
        if name in FACTORS and low < 0:
            raise ValueError(
                f"bounds of '{name}' must be 0 or more (a factor is a "
                f"multiple of the nominal value; 0 removes it), got "
                f"{pair!r}")
        checked[name] = (low, high)
    return checked


def check_names(loop, name, bounds):
    """Refuse a name of `bounds` that is neither a factor nor a parameter.
    """
    valid = set(FACTORS) | blocks.parameter_names(loop)
    unknown = [key for key in bounds if key not in valid]
    if unknown:
        factors = ', '.join(f'{factor} ({meaning})' for factor, meaning
                            in FACTOR_MEANINGS.items())
        raise UnknownNameError(
            f"name in bounds (a factor: {factors}; or a parameter of loop "
            f"'{name}')", unknown, valid)


def _whose(name):
    return ' (nominal)' if name in FACTORS else " (the loop's)"


def _grid_point(loop, variant, bounds):
    """A grid variant's point in the box, and why the box cannot hold it.

    Each searched name takes the variant's value, else the loop's (a
    factor: nominal).  The box holds the variant where the point lies in
    the bounds and its `box_variant` runs every parameter as the variant.
    """
    own = settings(variant)
    point = {name: float(own[name]) if name in own
             else 1.0 if name in FACTORS else float(loop_value(loop, name))
             for name in bounds}
    reasons = [f"{name} {point[name]:.6g}{'' if name in own else _whose(name)}"
               f" is outside [{low:g}, {high:g}]"
               for name, (low, high) in bounds.items()
               if not low <= point[name] <= high]
    if not reasons:
        box = box_variant(point)
        differ = sorted(key for key in {*box, *variant} if not same_value(
            run_value(loop, box, key), run_value(loop, variant, key)))
        unsearched = {key: value for key, value in own.items()
                      if key not in bounds and (
                          key in differ if key not in FACTORS
                          else not same_value(value, 1))}
        if differ:
            reasons.append(
                f"sets {describe(unsearched)}, which bounds do not search"
                if unsearched else f"runs {', '.join(differ)} otherwise "
                "than the box's plant at its point")
    return list(point.values()), reasons


def grid_start(loop, grid, bounds, budget):
    """The grid's points (rows), refusing an empty grid, one larger than
    the budget, or a variant the box cannot hold (naming them)."""
    if grid is None:
        return np.empty((0, len(bounds)))
    grid = list(grid)
    if not grid:
        raise ValueError("grid is empty (filtered to nothing?): pass "
                         "grid=None to start the search without one")
    if len(grid) > budget:
        raise ValueError(
            f"grid has {len(grid)} variants, more than budget={budget} "
            f"runs: raise the budget to {len(grid)} or more, or give fewer "
            "variants")
    rows, refused = [], []
    for j, variant in enumerate(grid):
        row, reasons = _grid_point(loop, variant, bounds)
        rows.append(row)
        if reasons:
            refused.append(f"{label(variant, j)!r} ({'; '.join(reasons)})")
    if refused:
        more = (f' and {len(refused) - _NAMED} more'
                if len(refused) > _NAMED else '')
        raise ValueError(
            f"{len(refused)} of the grid's {len(grid)} variants lie outside "
            f"the box: {', '.join(refused[:_NAMED])}{more}; widen bounds or "
            "add the names to them, or leave those variants out of grid")
    return np.array(rows, dtype=float)
