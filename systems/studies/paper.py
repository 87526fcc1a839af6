"""The seed paper's simulation section: its scenario, runs and table.

`run_paper_scenario` simulates the paper-style scenario (set-points
`PAPER_SETPOINTS`, each held `PAPER_HOLD` seconds) with the adaptive loop,
the same loop with an ideal current and the PID baseline, and resolves
the largest set-point step on a fine grid (`resolve_step`: the voltage's
decay there lasts a millisecond or two, which the 5 ms samples do not
show).  `metrics_table` is the table the ``interlaced`` command prints,
`write_response_csv` writes a response as CSV, with its units in a side
file.  The command line, the
notebooks and the tests use these.
"""

import csv
import pathlib
import time
from typing import NamedTuple

import numpy as np

from systems.analysis.metrics import (
    SETTLING_BAND,
    metrics,
    move_metrics,
    split_moves,
)
from systems.loops.builders import adaptive_loop, pid_loop
from systems.loops.parameters import NOMINAL_PLANT
from systems.loops.scenarios import (
    ESTIMATE_CHOICES,
    PAPER_HOLD,
    PAPER_SETPOINTS,
    setpoint_steps,
)
from systems.loops.signals import (
    SIGNALS,
    STEPS_ATTRIBUTE,
    Signal,
    signals_of,
)
from systems.simulation.routes import choose
from systems.simulation.simulator import simulate

__all__ = ['run_paper_scenario', 'initial_estimates', 'metrics_table',
           'resolve_step', 'largest_step', 'write_response_csv',
           'units_path',
           'PaperRuns', 'StepDetail', 'DETAIL_STEP',
           'DETAIL_WINDOW']

#: Choices of initial estimates: ``a1, a2, b0`` at half their true values
#: (so that the adaptive law has something to do), or at the true values.

#: Sampling step of `resolve_step` [s]: ten samples per millisecond, so
#: that the voltage's decay after a set-point step (time constant
#: ``L/kp`` = 1 ms with the nominal current loop) is drawn by its samples.
DETAIL_STEP = 1e-4

#: Window of `resolve_step` around the step [s]: from 10 ms before (a
#: set-point given as samples ramps over the 5 ms before) to 30 ms after.
DETAIL_WINDOW = (-0.010, 0.030)


class StepDetail(NamedTuple):
    """A set-point step simulated again on a fine grid.

    Attributes
    ----------
    step_time : float
        When the set-point reaches its new value [s] (`largest_step`).
    response : TimeResponseData
        The loop's response over the window around `step_time`, on a grid
        of `DETAIL_STEP` (the same states as the run it was cut from, to
        the solver's tolerance).
    """

    step_time: float
    response: object


class PaperRuns(NamedTuple):
    """The runs of `run_paper_scenario`, named as `paper_figures` takes them.

    Attributes
    ----------
    adaptive : TimeResponseData
        `adaptive_loop()`: motor, PI current loop and monitor.
    pid : TimeResponseData
        `pid_loop()`.
    adaptive_ideal : TimeResponseData
        `adaptive_loop(ideal_current=True)`.
    step_detail : StepDetail
        The adaptive run's largest set-point step on a fine grid.
    """

    adaptive: object
    pid: object
    adaptive_ideal: object
    step_detail: StepDetail


def initial_estimates(kind='half', truth=None):
    """Initial estimates of the adaptive law for the paper scenario.

    Parameters
    ----------
    kind : {'half', 'nominal'}, optional
        ``'half'``: ``a1, a2, b0`` at half their true values; ``'nominal'``:
        at the true values.  Either way ``p = 1/b0_hat``.
    truth : dict, optional
        True ``a1, a2, b0`` (default `NOMINAL_PLANT`).

    Returns
    -------
    dict
        ``a1, a2, b0, p`` for `systems.simulate`'s ``estimates``.
    """
    if kind not in ESTIMATE_CHOICES:
        raise ValueError(f"kind must be one of {ESTIMATE_CHOICES}, "
                         f"got {kind!r}")
    truth = NOMINAL_PLANT if truth is None else truth
    scale = 0.5 if kind == 'half' else 1.0
    estimates = {key: scale * truth[key] for key in ('a1', 'a2', 'b0')}
    return {**estimates, 'p': 1 / estimates['b0']}


def largest_step(resp):
    """The time of the largest set-point step of a response [s].

    For a set-point given as steps, its instant; for one given as samples
    (a ramp between two of them, as python-control interpolates), the
    ramp's end, the first sample at the new value.  A record without a
    step gives its start, where the set-point meets the reference model
    at rest.
    """
    t, signals = signals_of(resp)
    v = signals['v']
    jumps = np.abs(np.diff(v))
    if not np.any(jumps):
        return float(t[0])
    return float(t[np.argmax(jumps) + 1])


def resolve_step(loop, resp, step_time=None, *, window=DETAIL_WINDOW,
                 dt=DETAIL_STEP, **simulate_kwargs):
    """Simulate the loop again around a set-point step, on a fine grid.

    The run restarts from the state of `resp` at the sample where the
    window begins and follows the same set-point (its steps, where it was
    given as steps; else interpolated linearly between the samples of
    `resp`, as the solver saw them).

    Parameters
    ----------
    loop : InterconnectedSystem
        The loop that produced `resp`.
    resp : TimeResponseData
        Its response (with states, as `systems.simulate` returns it).
    step_time : float, optional
        The step's time [s] (`largest_step`); default the largest step of
        `resp`.
    window : (float, float), optional
        Start and end of the window relative to `step_time` [s]; the start
        is moved back to a sample of `resp` and not before its start.
    dt : float, optional
        Sampling step of the new run [s].
    **simulate_kwargs
        ``params`` and solver options given to `systems.simulate` for
        `resp` (initial states and estimates come from `resp`).

    Returns
    -------
    StepDetail
    """
    t = np.asarray(resp.time)
    step_time = largest_step(resp) if step_time is None else float(step_time)
    if not t[0] <= step_time <= t[-1]:
        raise ValueError(f"step_time {step_time} s is outside the record "
                         f"[{t[0]}, {t[-1]}] s")
    first = max(0, int(np.searchsorted(t, step_time + window[0],
                                       side='right')) - 1)
    end = min(t[-1], step_time + window[1])
    timepts = t[first] + dt * np.arange(round((end - t[first]) / dt) + 1)
    steps = (getattr(resp, STEPS_ATTRIBUTE, None) or {}).get('v')
    v = steps.on(timepts) if steps is not None else np.interp(
        timepts, t, signals_of(resp)[1]['v'])
    state = dict(zip(loop.state_labels, np.asarray(resp.states)[:, first],
                     strict=True))
    detail = simulate(loop, timepts, v, initial_state=state,
                      **simulate_kwargs)
    return StepDetail(step_time, detail)


def _timed(progress, label, run, loop=None):
    if progress is None:
        return run()
    if loop is not None:
        route = choose(loop)
        label = f'{label} [{route.method}, {route.path} path]'
    progress(f"  {label} ...")
    tic = time.perf_counter()
    result = run()
    seconds = time.perf_counter() - tic
    progress(f" {seconds:.1f} s\n" if seconds >= 1 else
             f" {1e3 * seconds:.0f} ms\n")
    return result


def run_paper_scenario(estimates='half', *, setpoints=PAPER_SETPOINTS,
                       hold=PAPER_HOLD, progress=None):
    """Simulate the paper scenario with the three loops, once each.

    The nominal plant and gains, the toolbox's default solver and
    tolerances, responses every 5 ms; the adaptive loop's largest
    set-point step again every `DETAIL_STEP`.

    Parameters
    ----------
    estimates : {'half', 'nominal'}, optional
        Initial estimates of the adaptive loops; see `initial_estimates`.
    setpoints : sequence of float, optional
        Desired angles [rad], each held for `hold` seconds.
    hold : float, optional
        Time at each set-point [s], a multiple of 5 ms.
    progress : callable, optional
        Called with a line of text as each simulation starts (naming the solver
        and path `systems.simulation.routes.choose` gives it) and ends (with
        the time it took); ``print`` with ``end=''`` and ``flush=True`` shows
        them.

    Returns
    -------
    PaperRuns
        Its fields are the arguments of `systems.figures.paper_figures`.
    """
    timepts, v = setpoint_steps(setpoints, hold)
    start = initial_estimates(estimates)
    adaptive, pid = adaptive_loop(), pid_loop()
    ideal = adaptive_loop(ideal_current=True)
    runs = {
        'adaptive': _timed(progress, 'adaptive loop (motor, PI current '
                           'loop)', lambda: simulate(adaptive, timepts, v,
                                                     estimates=start),
                           adaptive),
        'pid': _timed(progress, 'PID loop', lambda: simulate(
            pid, timepts, v), pid),
        'adaptive_ideal': _timed(
            progress, 'adaptive loop, ideal current', lambda: simulate(
                ideal, timepts, v, estimates=start), ideal),
    }
    detail = _timed(progress, f'largest step again every '
                    f'{1e3 * DETAIL_STEP:g} ms', lambda: resolve_step(
                        adaptive, runs['adaptive']))
    return PaperRuns(**runs, step_detail=detail)


def _move_labels(pieces):
    labels = []
    for piece in pieces:
        _, signals = signals_of(piece)
        v = signals['v']
        origin = signals['theta'][0] if v[0] == v[-1] else v[0]
        labels.append(f'{origin:g} -> {v[-1]:g} rad')
    return labels


def _cell(value, fmt):
    if np.isnan(value):
        return 'n/a'
    if np.isinf(value):
        return 'not settled'
    return format(value, fmt)


def metrics_table(responses):
    """A plain-text table of tracking metrics, one column per loop.

    Parameters
    ----------
    responses : dict
        Column heading -> `TimeResponseData`, all on the same set-points.

    Returns
    -------
    str
        Integral of absolute error, largest error, peak current and peak
        voltage over the whole record; settling time and overshoot of each
        set-point move (`systems.metrics` on that move).
    """
    whole = {name: metrics(resp) for name, resp in responses.items()}
    moves = {name: move_metrics(resp) for name, resp in responses.items()}
    first = next(iter(responses.values()))
    move_labels = _move_labels(split_moves(first))

    rows = [('whole record', None, None)]
    rows += [('  IAE, integral of |theta - yr| [rad s]', 'iae', '.4f'),
             ('  largest |theta - yr| [rad]', 'max_abs_error', '.4f'),
             ('  peak current |i| [A]', 'peak_current', '.2f'),
             ('  peak voltage |u| [V]', 'peak_voltage', '.1f')]
    per_move = [
        (f'settling time to {100 * SETTLING_BAND:g} % [s]',
         'settling_time', '.2f'),
        ('overshoot [%]', 'overshoot', '.2f')]

    table = [(label, None if key is None else
              [_cell(whole[name][key], fmt) for name in responses])
             for label, key, fmt in rows]
    for title, key, fmt in per_move:
        table.append((title, None))
        table += [(f'  move {k + 1}: {move}',
                   [_cell(moves[name][k][key], fmt) for name in responses])
                  for k, move in enumerate(move_labels)]
    return _columns_text(['metric', *responses], table)


# Spaces between two columns of `metrics_table`, at the least.
_COLUMN_GAP = 3


def _columns_text(header, table):
    """`table` as text: labels on the left, cells right-aligned.

    Every column is as wide as its widest cell or heading, and columns
    stand at least three spaces apart, so that no two cells run
    together whatever their width ("not settled", a long heading).
    """
    cells = [header[1:]] + [row for _, row in table if row is not None]
    labels = [header[0], *(label for label, _ in table)]
    label_width = max(44, max(map(len, labels)) + _COLUMN_GAP)
    widths = [max(len(row[k]) for row in cells) + _COLUMN_GAP
              for k in range(len(header) - 1)]

    def line(label, row):
        cells = '' if row is None else ''.join(
            f'{cell:>{width}}'
            for cell, width in zip(row, widths, strict=True))
        return f'{label:<{label_width}}{cells}'.rstrip()

    head = line(header[0], header[1:])
    lines = [head, '-' * len(head)]
    lines += [line(label, row) for label, row in table]
    return '\n'.join(lines)


def units_path(path):
    """The side file of `write_response_csv` for the CSV file `path`."""
    path = pathlib.Path(path)
    return path.with_name(f'{path.stem}.units.csv')


def write_response_csv(resp, path):
    """Write a response as CSV: time, the inputs, then the outputs.

    The file has one heading row and numbers only, so that ``pandas.read_csv``
    and ``numpy.genfromtxt(..., names=True)`` read it as it is.  Headings are
    the signal names, but for the Lyapunov function ``V``, written as
    ``V2_lyapunov`` (`systems.loops.signals`).  The units go to a side file,
    ``<stem>.units.csv`` (`units_path`), with the columns ``column, unit,
    meaning``, one row per column of the data file; a signal
    `systems.loops.signals.SIGNALS` does not know has an empty unit and the
    meaning "no unit declared".

    Parameters
    ----------
    resp : TimeResponseData
        A response of `systems.simulate` (or any with labelled signals).
    path : path-like
        The file to write (overwritten); the side file beside it too.

    Returns
    -------
    list of str
        The column headings: ``time``, the input and the output headings.
    """
    t = np.asarray(resp.time)
    columns = {'time': t}
    inputs = np.asarray(resp.inputs).reshape(len(resp.input_labels), -1)
    outputs = np.asarray(resp.outputs).reshape(len(resp.output_labels), -1)
    for label, row in zip(resp.input_labels, inputs, strict=True):
        columns[label] = np.broadcast_to(row, t.shape)
    for label, row in zip(resp.output_labels, outputs, strict=True):
        if label in columns:
            raise ValueError(f"signal {label!r} is both an input and an "
                             "output of the response: its CSV columns "
                             "would share a heading")
        columns[label] = row
    described = [SIGNALS.get(label, Signal(label, '', 'no unit declared'))
                 for label in columns]
    headings = [signal.column for signal in described]
    twice = sorted({h for h in headings if headings.count(h) > 1})
    if twice:
        raise ValueError(f"the response's signals {list(columns)} would "
                         f"give two CSV columns the heading {twice[0]!r} "
                         f"(see systems.loops.signals.SIGNALS)")
    with open(path, 'w', newline='') as file:
        writer = csv.writer(file)
        writer.writerow(headings)
        writer.writerows(zip(*(map(repr, map(float, column))
                               for column in columns.values()),
                             strict=True))
    with open(units_path(path), 'w', newline='') as file:
        writer = csv.writer(file)
        writer.writerow(['column', 'unit', 'meaning'])
        writer.writerows([signal.column, signal.unit, signal.meaning]
                         for signal in described)
    return headings
