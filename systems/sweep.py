"""Parameter sweeps: many simulations, one record each, nothing lost."""

import csv
import json
import pickle
from concurrent.futures import as_completed

import cloudpickle
import numpy as np

from .metrics import metrics
from .simulation import (
    simulate,
    simulate_batch,
    takes_estimates,
    validate_variants,
)

__all__ = ['sweep', 'CHUNK', 'records_to_rows', 'write_csv', 'read_csv',
           'to_dataframe']


#: Variants per chunk of a sweep whose batch size is chosen automatically.
CHUNK = 64


def _record(name, index, variant):
    return {'loop': name, 'index': index,
            'label': getattr(variant, 'label', None),
            'params': dict(variant), 'ok': False, 'error': None,
            'metrics': None}


def _finish_record(record, result, measure):
    """Fill a record from a response, or from the exception of its run."""
    try:
        if isinstance(result, Exception):
            raise result
        record['metrics'] = measure(result)
        record['ok'] = True
    except Exception as error:      # recorded: one failure stops no other
        record['error'] = f"{type(error).__name__}: {error}"
    return record


def _chunk_records(payload):
    """Simulate one loop on a chunk of variants; yield their records.

    A chunk of several variants is integrated together (`simulate_batch`);
    with `batch_size` 1, or where the caller asked for python-control,
    each variant runs apart (`simulate`).  Records are yielded one by one
    as they are measured, so that each can be saved at once.
    """
    loop, measure, name, indices, variants, timepts, v, kwargs, \
        batch_size = payload
    records = [_record(name, index, variant)
               for index, variant in zip(indices, variants, strict=True)]
    apart = batch_size == 1 or len(variants) == 1 or \
        not kwargs.get('use_fast_path', True)
    if apart:
        results = []
        for variant in variants:
            try:
                results.append(simulate(loop, timepts, v,
                                        params=dict(variant), **kwargs))
            except Exception as error:
                results.append(error)
    else:
        batch_kwargs = {k: a for k, a in kwargs.items()
                        if k != 'use_fast_path'}
        try:
            results = simulate_batch(
                loop, timepts, v, [dict(p) for p in variants],
                batch_size=batch_size, return_exceptions=True,
                **batch_kwargs)
        except Exception as error:  # the whole chunk refused
            results = [error] * len(variants)
    for record, result in zip(records, results, strict=True):
        yield _finish_record(record, result, measure)


def _run_chunk(payload):
    """`_chunk_records` as a list (what a worker sends back)."""
    return list(_chunk_records(payload))


def _progress_bar(total, enabled):
    if not enabled:
        return None
    from tqdm.auto import tqdm
    return tqdm(total=total, desc='sweep', unit='run')


def _run_shipped(loop_and_measure, rest):
    """`_run_chunk` in a worker, the loop and measure sent cloudpickled.

    python-control's interconnected systems hold closures that the
    standard pickle (what process pools use) refuses.
    """
    loop, measure = pickle.loads(loop_and_measure)
    return _run_chunk((loop, measure, *rest))


def _jsonable(value):
    """Parameters and metrics as JSON types (arrays as nested lists)."""
    if isinstance(value, dict):
        return {key: _jsonable(item) for key, item in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return np.asarray(value, dtype=float).tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _read_record_file(path):
    """Finished records of a record file, by (loop, index).

    A last line cut short by an interruption is ignored: that run is
    simply missing and runs again.
    """
    done = {}
    try:
        with open(path) as file:
            lines = file.read().splitlines()
    except FileNotFoundError:
        return done
    for line in lines:
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        done[(record['loop'], record['index'])] = record
    return done


def sweep(loops, variants, timepts, v, *, estimates=None, executor=None,
          progress=True, measure=None, record_file=None, batch_size=None,
          **simulate_kwargs):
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
        Runs the chunks of variants (a process pool, or a Dask or Ray
        executor); in this process, one after the other, when None.  The
        records are the same either way (to the solver's tolerance where
        the chunks differ).
    progress : bool, optional
        Show a progress bar (tqdm; in notebooks too).
    record_file : str or path, optional
        A JSON-lines file to which each record is appended as soon as its
        run finishes, so that an interrupted sweep (Ctrl-C, a killed
        worker) keeps what it finished.  Records already in the file are
        not run again: rerunning the same sweep resumes it.  A record in
        the file for the same loop and variant index but other parameters
        is an error (the file belongs to another study).
    batch_size : int, optional
        Variants of a loop integrated together (`simulate_batch`) in one
        chunk, each chunk one task of the executor; 1 runs every variant
        apart with `simulate`.  By default, without an executor, chunks of
        `CHUNK` (64) variants, within which `simulate_batch` chooses the
        batch size by measurement; with an executor one variant per task
        (a killed worker then loses one run; give a batch_size to
        integrate chunks in the workers, at least as many as workers).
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
        order: ``loop`` (name), ``index`` (of the variant), ``label``,
        ``params``, ``ok``, ``error``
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
        validate_variants(loop, variants, name)
    timepts = np.asarray(timepts, dtype=float)
    measure = metrics if measure is None else measure
    if batch_size is not None and (int(batch_size) != batch_size
                                   or batch_size < 1):
        raise ValueError(f"batch_size must be a positive integer or None, "
                         f"got {batch_size!r}")
    runs, kwargs_of = [], {}
    for name, loop in loops.items():
        kwargs = dict(simulate_kwargs)
        if estimates is not None and takes_estimates(loop):
            kwargs['estimates'] = estimates
        kwargs_of[name] = kwargs
        runs += [(name, index) for index in range(len(variants))]
    records = {}
    if record_file is not None:
        for key, record in _read_record_file(record_file).items():
            name, index = key
            if name not in loops or index >= len(variants):
                continue
            if record['params'] != _jsonable(dict(variants[index])):
                raise ValueError(
                    f"record file {record_file} holds variant {index} of "
                    f"loop '{name}' with other parameters: it belongs to "
                    "another study")
            records[key] = {**record, 'params': dict(variants[index])}
    missing = [run for run in runs if run not in records]
    if batch_size is not None:
        size = int(batch_size)
    else:
        size = CHUNK if executor is None else 1
    chunks = []
    for name in loops:
        indices = [index for loop_name, index in missing
                   if loop_name == name]
        chunks += [(name, indices[k:k + size])
                   for k in range(0, len(indices), size)]

    def payload(name, indices):
        return (name, indices, [variants[k] for k in indices], timepts, v,
                kwargs_of[name], batch_size)

    def finish(chunk_records):
        for record in chunk_records:
            records[(record['loop'], record['index'])] = record
        if record_file is not None:
            with open(record_file, 'a') as file:
                for record in chunk_records:
                    file.write(json.dumps(_jsonable(record)) + '\n')
        if bar is not None:
            bar.update(len(chunk_records))

    bar = _progress_bar(len(missing), progress)
    try:
        if executor is None:
            for name, indices in chunks:
                for record in _chunk_records((loops[name], measure,
                                              *payload(name, indices))):
                    finish([record])
        else:
            shipped = {name: cloudpickle.dumps((loop, measure))
                       for name, loop in loops.items()}   # once per loop
            futures = [executor.submit(_run_shipped, shipped[name],
                                       payload(name, indices))
                       for name, indices in chunks]
            for future in as_completed(futures):
                finish(future.result())
    finally:
        if bar is not None:
            bar.close()
    return [records[run] for run in runs]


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

