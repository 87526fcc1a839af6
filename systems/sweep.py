"""Parameter sweeps: many simulations, one record each, nothing lost."""

import csv
import json
import pickle

import cloudpickle
import numpy as np

from .errors import UnknownNameError
from .metrics import metrics
from .simulation import simulate, takes_estimates, validate_params

__all__ = ['sweep', 'records_to_rows', 'write_csv', 'read_csv',
           'to_dataframe']


def _run_one(payload):
    """Simulate one (loop, variant) and return its record (in a worker).

    The loop travels cloudpickled: python-control's interconnected systems
    hold closures that the standard pickle refuses.
    """
    loop_bytes, measure_bytes, name, variant, timepts, v, kwargs = payload
    record = {'loop': name, 'label': getattr(variant, 'label', None),
              'params': dict(variant), 'ok': False, 'error': None,
              'metrics': None}
    try:
        resp = simulate(pickle.loads(loop_bytes), timepts, v,
                        params=dict(variant), **kwargs)
        record['metrics'] = pickle.loads(measure_bytes)(resp)
        record['ok'] = True
    except Exception as error:      # recorded: one failure stops no other
        record['error'] = f"{type(error).__name__}: {error}"
    return record


def _progress_bar(total, enabled):
    if not enabled:
        return None
    from tqdm.auto import tqdm
    return tqdm(total=total, desc='sweep', unit='run')


def sweep(loops, variants, timepts, v, *, estimates=None, executor=None,
          progress=True, measure=None, **simulate_kwargs):
    """Simulate every loop on every variant and record the metrics.

    Parameters
    ----------
    loops : dict
        Name to closed loop (e.g. ``{'adaptive': adaptive_loop(),
        'pid': pid_loop()}``).
    variants : list of dict
        Parameter overrides, any names `simulate` takes (plant parameters,
        gains); a `Variant` also gives its label.
    timepts, v : array_like
        Time points and set-point, as for `simulate`, shared by all runs.
    estimates : dict, optional
        Initial estimates, applied to the loops that have an adaptive law.
    executor : concurrent.futures.Executor, optional
        Runs the simulations (a process pool, or a Dask or Ray executor);
        in this process, one after the other, when None.  The records are
        the same either way.
    progress : bool, optional
        Show a progress bar (tqdm; in notebooks too).
    measure : callable, optional
        Maps a response to the record's ``metrics`` dict; `metrics` by
        default.  It runs where the simulation runs, so only
        the numbers travel back from a worker.
    **simulate_kwargs
        Passed to `simulate` (``solve_ivp_method``, ``solve_ivp_kwargs``,
        ``initial_state``).

    Returns
    -------
    list of dict
        One record per (loop, variant), loops outermost, in the given
        order: ``loop`` (name), ``label``, ``params``, ``ok``, ``error``
        (None or the message of the exception the run raised) and
        ``metrics`` (the dict of `measure`, None if the run failed).

    Raises
    ------
    UnknownNameError
        Before any run, for a variant naming a parameter that a loop does
        not have.
    ValueError, TypeError
        Before any run, for a variant value that a block refuses (see
        `validate_params`).
    """
    loops, variants = dict(loops), list(variants)
    for name, loop in loops.items():
        for index, variant in enumerate(variants):
            try:
                validate_params(loop, variant)
            except UnknownNameError as error:
                raise UnknownNameError(
                    f"parameter in variant {index} for loop '{name}'",
                    error.unknown, loop.params) from None
            except (ValueError, TypeError) as error:
                raise type(error)(f"variant {index} for loop '{name}': "
                                  f"{error}") from None
    timepts = np.asarray(timepts, dtype=float)
    measure_bytes = cloudpickle.dumps(
        metrics if measure is None else measure)
    payloads = []
    for name, loop in loops.items():
        kwargs = dict(simulate_kwargs)
        if estimates is not None and takes_estimates(loop):
            kwargs['estimates'] = estimates
        loop_bytes = cloudpickle.dumps(loop)
        payloads += [(loop_bytes, measure_bytes, name, variant, timepts, v,
                      kwargs)
                     for variant in variants]

    bar = _progress_bar(len(payloads), progress)
    records = []
    try:
        if executor is None:
            for payload in payloads:
                records.append(_run_one(payload))
                if bar is not None:
                    bar.update()
        else:
            futures = [executor.submit(_run_one, p) for p in payloads]
            for future in futures:
                records.append(future.result())
                if bar is not None:
                    bar.update()
    finally:
        if bar is not None:
            bar.close()
    return records


def records_to_rows(records):
    """Flat rows for a table: ``params.<name>`` and ``metrics.<name>``.

    Parameter values are JSON-encoded when they are not plain numbers
    (``Gamma`` as a matrix, say), so that `read_csv` can restore them.
    """
    rows = []
    for record in records:
        row = {'loop': record['loop'], 'label': record.get('label'),
               'ok': record['ok'], 'error': record['error']}
        for name, value in record['params'].items():
            row[f'params.{name}'] = (
                float(value) if np.ndim(value) == 0
                else json.dumps(np.asarray(value).tolist()))
        for name, value in (record['metrics'] or {}).items():
            row[f'metrics.{name}'] = value
        rows.append(row)
    return rows


def write_csv(records, path):
    """Write sweep records to a CSV file (one row per record)."""
    rows = records_to_rows(records)
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with open(path, 'w', newline='') as file:
        writer = csv.DictWriter(file, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)


def _cell(text):
    if text == '':
        return None
    try:
        return float(text)
    except ValueError:
        return json.loads(text) if text.startswith('[') else text


def read_csv(path):
    """Read records written by `write_csv` (labels and errors as text)."""
    records = []
    with open(path, newline='') as file:
        for row in csv.DictReader(file):
            params, values = {}, {}
            for key, text in row.items():
                if key.startswith('params.') and text != '':
                    value = _cell(text)
                    params[key[7:]] = (np.asarray(value)
                                       if isinstance(value, list) else value)
                elif key.startswith('metrics.') and text != '':
                    values[key[8:]] = float(text)
            ok = row['ok'] == 'True'
            records.append({
                'loop': row['loop'], 'label': row['label'] or None,
                'params': params, 'ok': ok, 'error': row['error'] or None,
                'metrics': values if ok else None})
    return records


def to_dataframe(records):
    """Records as a pandas DataFrame (pandas is optional, not required)."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("to_dataframe needs pandas, which the toolbox "
                          "does not depend on; install it or use "
                          "write_csv") from None
    return pd.DataFrame(records_to_rows(records))

