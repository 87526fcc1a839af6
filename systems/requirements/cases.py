"""The cases of a verify report: its variants and its table's columns.

A report's verdicts cannot mislead: `check_variants` refuses no variant
(a grid filtered to nothing would certify the loops against nothing) and
a label that two variants carry (a check by label would reach one of
them); `check_columns` refuses a requirement named as another column of
the table (``loop``, ``variant``, ``error``, a factor or parameter a
variant sets): the margins keep the requirements' names as their
columns, so that ``table[report.names]`` is the margins, rather than
being namespaced; `run_table` gives each factor and parameter column the
value each run used, the loop's own where a variant does not set it.
`systems.verify` applies the checks before any run.
"""

from collections.abc import Mapping

import numpy as np

from systems.loops.variations import run_values, settings

__all__ = ['TABLE_COLUMNS', 'label', 'value_names', 'check_columns',
           'check_variants', 'run_table']

#: The columns of `VerifyReport.to_dataframe` besides the factors and
#: the margins: no requirement or factor may take their names.
TABLE_COLUMNS = ('loop', 'variant', 'error')


def label(variant, index):
    """A variant's label: its own, or ``'variant <index>'`` for a dict."""
    own = getattr(variant, 'label', None)
    return f'variant {index}' if own is None else own


def value_names(variants):
    """The table's factor and parameter columns: every name a variant
    sets (`systems.loops.variations.settings`), sorted."""
    return sorted({name for variant in variants
                   for name in settings(variant)})


def check_columns(requirements, names):
    """Refuse a requirement or factor named as another column of the table.

    Parameters
    ----------
    requirements : sequence of str
        The requirements' names (the margins' columns).
    names : sequence of str
        The factor and parameter columns (`value_names`).

    Raises
    ------
    ValueError
        Naming the clash and the way out: rename the requirement (its
        name is free text, e.g. ``'error <= 0.1 rad'``).
    """
    for name in names:
        if name in TABLE_COLUMNS:
            raise ValueError(
                f"a variant sets {name!r}, a column the report's table "
                f"keeps for itself ({', '.join(TABLE_COLUMNS)}); give the "
                "factor another name")
    taken = {**dict.fromkeys(TABLE_COLUMNS, 'column'),
             **dict.fromkeys(names, 'factor or parameter column')}
    for name in requirements:
        if name in taken:
            raise ValueError(
                f"requirement {name!r} would share its column with the "
                f"report's {taken[name]} {name!r}; rename the requirement "
                f"(its name is free text, e.g. {f'{name} limit'!r})")


def check_variants(variants):
    """The labels of a report's variants, refusing none or a repeated one.

    Parameters
    ----------
    variants : list of dict
        `Variant` objects (labelled) or plain dicts (``'variant <j>'``).

    Returns
    -------
    list of str

    Raises
    ------
    ValueError
        For no variant (a grid filtered to nothing would certify the
        loops against nothing) and for a label that two variants carry,
        naming them.
    """
    if not variants:
        raise ValueError(
            "variants is empty: a report over no plant would pass without "
            "a single run; give at least one variant ([{}] checks the "
            "loops as they are; systems.physical_grid(...) a grid)")
    labels = [label(v, j) for j, v in enumerate(variants)]
    repeated = {name: [j for j, other in enumerate(labels) if other == name]
                for name in labels if labels.count(name) > 1}
    if repeated:
        which = '; '.join(f'{name!r}: variants {indices}'
                          for name, indices in repeated.items())
        raise ValueError(
            f"variant labels repeat ({which}): a check by label would "
            "reach only one of them; give each variant its own label "
            "(systems.Variant(params, factors, label=...)) or leave out "
            "the repeated ones")
    return labels


def run_table(loops, variants):
    """``values[loop][variant]``: each name of `value_names` with the value
    the run used (`systems.loops.variations.run_values`).

    Parameters
    ----------
    loops : dict or sequence of str
        Name to loop; names alone give NaN where a variant does not set
        a name (the loop's value is not known).
    variants : list of dict
    """
    names = value_names(variants)
    if isinstance(loops, Mapping):
        return tuple(tuple(run_values(loop, variant, names)
                           for variant in variants)
                     for loop in loops.values())
    nan = {name: np.nan for name in names}
    return tuple(tuple({**nan, **settings(variant)} for variant in variants)
                 for _ in loops)
