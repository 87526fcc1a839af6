"""Sweep records: what a run's record holds, read back, as a table.

A record is a dict: ``study`` (its name in the store, None without one),
``loop`` (name), ``index`` (of the variant), ``label``, ``factors`` (of a
`Variant`: ``{'payload': 2, ...}``), ``params`` (the overrides), ``ok``,
``error`` (None, or ``'DivergenceError: ...'`` for a run whose simulation
failed) and ``metrics`` (the measure's value; None for a failed run).
`sweep` returns them, `load_records` reads them from a store and
`to_dataframe` makes a table of them.
"""

import functools
import json
import numbers
import sqlite3

import numpy as np

from systems.errors import UnknownNameError
from systems.sweeps.store import StoreError, damaged, decode_result, open_store

__all__ = ['load_records', 'to_dataframe', 'make_record', 'storable',
           'measure_name', 'RECORD_FIELDS']

#: The fields of a record, in order.
RECORD_FIELDS = ('study', 'loop', 'index', 'label', 'factors', 'params',
                 'ok', 'error', 'metrics')


def make_record(study, loop, index, variant, result):
    """The record of a run from its variant and its `store.Result`."""
    return {'study': study, 'loop': loop, 'index': index,
            'label': getattr(variant, 'label', None),
            'factors': dict(getattr(variant, 'factors', {})),
            'params': dict(variant), 'ok': result.ok, 'error': result.error,
            'metrics': result.metrics}


def storable(value, where='value'):
    """`value` in the JSON types a store holds, or a TypeError saying where.

    numpy numbers become Python numbers, arrays and tuples lists (NaN and
    infinity are kept); mappings need string keys.
    """
    if value is None or type(value) in (float, int, bool, str):
        return value
    if isinstance(value, bool | str):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in 'biuf':
            raise TypeError(f"{where} is an array of {value.dtype}: a store "
                            "holds numbers, strings, lists and dicts")
        return value.tolist()
    if isinstance(value, list | tuple):
        return [storable(item, f'{where}[{k}]')
                for k, item in enumerate(value)]
    if isinstance(value, dict):
        bad = [key for key in value if not isinstance(key, str)]
        if bad:
            raise TypeError(f"{where} has a key {bad[0]!r} that is not a "
                            "string (a store keeps dicts with string keys)")
        return {key: storable(item, f'{where}[{key!r}]')
                for key, item in value.items()}
    raise TypeError(f"{where} is a {type(value).__qualname__}: a store holds "
                    "numbers, strings, lists and dicts (with string keys)")


def measure_name(measure):
    """A measure's qualified name, ``module.name``."""
    if isinstance(measure, functools.partial):
        return f"functools.partial({measure_name(measure.func)})"
    qualname = getattr(measure, '__qualname__', None)
    if qualname is None:                 # a callable object
        return f"{type(measure).__module__}.{type(measure).__qualname__}()"
    return f"{getattr(measure, '__module__', '?')}.{qualname}"


def _decode_member(label, factors, params):
    factors, params = json.loads(factors), json.loads(params)
    if not isinstance(factors, dict) or not isinstance(params, dict):
        raise ValueError("factors and params must be JSON objects")
    if label is not None and not isinstance(label, str):
        raise ValueError(f"label is {label!r}")
    return label, factors, params


def load_records(store, *, study=None, loop=None):
    """Read a store's records back (also while a study is writing it).

    Parameters
    ----------
    store : str or path
        A store written by `sweep`.
    study : str, optional
        The study's name (`sweep`'s ``study``); every study by default.
    loop : str, optional
        Only the runs of the loop of this name.

    Returns
    -------
    list of dict
        The records `sweep` returns (see the module notes), studies in the
        order they were written, each in its runs' order.  Runs not
        finished yet (a study still running, or stopped: call `sweep`
        again to finish it) are not listed.  Parameter arrays read back
        as lists.  `to_dataframe` makes a table of them.

    Raises
    ------
    FileNotFoundError
        For a path with no file.
    StoreError
        For a file that is no store or is damaged, and for records that
        cannot be decoded (named by study, loop and variant).
    UnknownNameError
        For a `study` or `loop` the store does not hold.
    """
    connection = open_store(str(store), readonly=True)
    try:
        names = [row[0] for row in connection.execute(
            'SELECT name FROM studies ORDER BY created, name')]
        if study is not None and study not in names:
            raise UnknownNameError(f"study in '{store}'", [study], names)
        rows = connection.execute(
            'SELECT s.name, m.loop, m.variant, m.label, m.factors, m.params,'
            ' r.key, r.ok, r.error, r.metrics, r.path, r.seconds '
            'FROM studies s JOIN members m ON m.study = s.id '
            'LEFT JOIN records r ON r.key = m.key '
            'WHERE (?1 IS NULL OR s.name = ?1) '
            'ORDER BY s.created, s.name, m.position', (study,)).fetchall()
    except sqlite3.DatabaseError as error:
        raise damaged(store, error) from error
    finally:
        connection.close()
    loops = {row[1] for row in rows}
    if loop is not None and loop not in loops:
        raise UnknownNameError(f"loop in '{store}'", [loop], loops)
    records, bad = [], []
    for name, loop_name, index, label, factors, params, *outcome in rows:
        if outcome[0] is None or loop not in (None, loop_name):
            continue                        # not finished, or not asked
        result = decode_result(str(store), *outcome)
        try:
            label, factors, params = _decode_member(label, factors, params)
            if isinstance(result, StoreError):
                raise ValueError(str(result))
        except (ValueError, TypeError) as problem:
            bad.append(f"study '{name}', loop '{loop_name}', variant "
                       f"{index}: {problem}")
            continue
        records.append({
            'study': name, 'loop': loop_name, 'index': index,
            'label': label, 'factors': factors, 'params': params,
            'ok': result.ok, 'error': result.error,
            'metrics': result.metrics})
    if bad:
        raise StoreError(
            f"store '{store}' holds {len(bad)} corrupt record(s), e.g. "
            f"{'; '.join(bad[:3])}. A sweep of the same study replaces "
            "them (it computes those runs again)")
    return records


def to_dataframe(records):
    """Records as a pandas DataFrame, one row per run.

    Columns: ``study, loop, index, label, ok, error``, then each factor
    (``payload``, ``friction``, ...), each parameter as ``params.<name>``
    and each entry of a dict-valued measure as its own column (the whole
    value as ``metrics`` otherwise).  pandas is optional: it is needed
    here only.

    Raises
    ------
    ImportError
        Without pandas.
    ValueError
        For a factor or metric whose name is already a column.
    """
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("to_dataframe needs pandas, which the toolbox "
                          "does not depend on: pip install pandas") from None
    rows, groups = [], ({}, {}, {})       # factors, params, metrics
    for record in records:
        row = {name: record[name] for name in
               ('study', 'loop', 'index', 'label', 'ok', 'error')}
        values = record['metrics']
        values = (values if isinstance(values, dict) else
                  {} if values is None else {'metrics': values})
        for group, items in zip(groups, (
                record['factors'], {f'params.{name}': value for name, value
                                    in record['params'].items()}, values),
                strict=True):
            for name, value in items.items():
                if name in row:
                    raise ValueError(
                        f"record of loop '{record['loop']}', variant "
                        f"{record['index']}: {name!r} is both a factor or "
                        "metric and another column; rename it")
                row[name] = value
                group.setdefault(name)
        rows.append(row)
    columns = ['study', 'loop', 'index', 'label', 'ok', 'error'] + [
        name for group in groups for name in group]
    return pd.DataFrame(rows, columns=columns)
