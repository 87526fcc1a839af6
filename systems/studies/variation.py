"""The parameter-variation study: adaptive against PID over a plant grid.

The grid, the scenario and the measurements are defined once here; the test
suite (``tests/test_parameter_variation.py``) asserts on them and ``python -m
systems.studies.variation`` regenerates the table shown in the README.
"""

import argparse
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from systems.analysis.metrics import metrics, move_metrics
from systems.loops.builders import adaptive_loop, pid_loop
from systems.loops.comparisons import feedforward_pid_loop
from systems.loops.scenarios import setpoint_steps
from systems.loops.signals import signals_of
from systems.loops.variations import physical_grid, physical_variant
from systems.sweeps.sweep import sweep

__all__ = ['study_grid', 'REPEATED_MOVES', 'REPEATED_HOLD',
           'STUDY_TOLERANCES', 'STUDY_NAME', 'study_measure', 'run_study',
           'study_table', 'pass_ratio', 'main']

#: Set-points of the study [rad]: two passes over the operating range
#: (0.5 -> 2.5 crosses horizontal, where gravity changes sign), so moves
#: 2-4 are repeated as moves 5-7.  Move 1 is a small step near theta = 0.
REPEATED_MOVES = (0.5, 2.5, -1.0, 0.5, 2.5, -1.0, 0.5)

#: Time at each set-point [s]: twice the reference model's 1.5 s.
REPEATED_HOLD = 3.0

#: The study's name in a store (`run_study`).
STUDY_NAME = 'parameter_variation'

#: The solver's tolerances of the study, whatever route runs it: loose
#: against the default (`systems.simulation.options.DEFAULT_TOLERANCES`),
#: tight against the metrics' 3 significant figures.
STUDY_TOLERANCES = {'rtol': 1e-6, 'atol': 1e-8}


def study_grid():
    """The 21 plant variants: payload, friction, resistance, combined.

    Payload none to three times nominal crossed with friction half to
    five times, resistance +-30 % (winding temperature), and four
    combinations of all three.
    """
    grid = physical_grid(payload=[0, 0.5, 1, 2, 3], friction=[0.5, 1, 5])
    grid += [physical_variant(resistance=r) for r in (0.7, 1.3)]
    grid += [physical_variant(payload=3, friction=5, resistance=1.3),
             physical_variant(payload=0, friction=0.5, resistance=0.7),
             physical_variant(payload=2, resistance=1.3),
             physical_variant(payload=0.5, friction=5, resistance=0.7)]
    return grid


def study_measure(resp):
    """Whole-record metrics plus the IAE and largest error of each move.

    Also ``final_error``, the largest ``|theta - yr|`` over the last 0.5 s
    (convergence), as plain floats and lists.
    """
    record = metrics(resp)
    moves = move_metrics(resp)
    record['move_iae'] = [m['iae'] for m in moves]
    record['move_max_error'] = [m['max_abs_error'] for m in moves]
    t = np.asarray(resp.time)
    _, signals = signals_of(resp)
    error = signals['theta'] - signals['yr']
    record['final_error'] = float(np.max(np.abs(error[t >= t[-1] - 0.5])))
    return record


def run_study(executor=None, progress=False, store=None):
    """Four loops on every variant of `study_grid` (nominal-model estimates).

    The adaptive loop starts from the nominal model's estimates (the
    default of `simulate`): the plant is not what the model said.  The
    PID keeps its nominal tuning.  Two loops separate the causes of the
    difference, each one block swapped: ``'frozen'``, the same law with
    its estimates frozen at the nominal model's (what adaptation buys),
    and ``'pid_ff'``, the PID with the nominal model's feed-forward
    current along the reference (what feed-forward buys).

    Parameters
    ----------
    executor : optional
        As `sweep` takes it (a process pool, a Dask client, ...).
    progress : bool, optional
        Show a progress bar.
    store : str or path, optional
        A sweep store (`systems.sweeps.store`): the study is kept there as
        ``'parameter_variation'`` and a second call resumes it (or reads
        it back, finished).

    Returns
    -------
    list of dict
        `sweep` records (adaptive first), metrics from `study_measure`.
    """
    timepts, v = setpoint_steps(REPEATED_MOVES, REPEATED_HOLD)
    loops = {'adaptive': adaptive_loop(monitor=False), 'pid': pid_loop(),
             'frozen': adaptive_loop(adapt=False, monitor=False),
             'pid_ff': feedforward_pid_loop()}
    return sweep(loops, study_grid(), timepts, v, executor=executor,
                 progress=progress, measure=study_measure, store=store,
                 study=None if store is None else STUDY_NAME,
                 solve_ivp_kwargs=STUDY_TOLERANCES)


def study_table(records):
    """A Markdown table: every variant, the four loops side by side."""
    by_loop = {}
    for record in records:
        by_loop.setdefault(record['loop'], []).append(record)
    lines = [
        '| variant | IAE adaptive | IAE frozen estimates | IAE PID '
        '| IAE PID + feed-forward | max error adaptive [rad] '
        '| max error PID [rad] | 2nd/1st pass IAE adaptive '
        '| peak current adaptive [A] | peak current PID [A] |',
        '|---|---|---|---|---|---|---|---|---|---|']
    for a, f, p, ff in zip(*(by_loop[name] for name in (
            'adaptive', 'frozen', 'pid', 'pid_ff')), strict=True):
        failed = [r for r in (a, f, p, ff) if not r['ok']]
        if failed:
            lines.append(f"| {a['label']} | " + ' | '.join(
                f"{r['loop']}: {r['error']}" for r in failed)
                + ' |' * (10 - len(failed)))
            continue
        ma, mp = a['metrics'], p['metrics']
        lines.append(
            f"| {a['label']} | {ma['iae']:.3f} | {f['metrics']['iae']:.3f} "
            f"| {mp['iae']:.3f} | {ff['metrics']['iae']:.3f} "
            f"| {ma['max_abs_error']:.3f} | {mp['max_abs_error']:.3f} "
            f"| {pass_ratio(ma):.2f} | {ma['peak_current']:.1f} "
            f"| {mp['peak_current']:.1f} |")
    return '\n'.join(lines)


def pass_ratio(values):
    """IAE of the second pass (moves 5-7) over the first (moves 2-4)."""
    iae = values['move_iae']
    return sum(iae[4:7]) / sum(iae[1:4])


def main(argv=None):
    """Run the study and write the Markdown table (``--out``)."""
    parser = argparse.ArgumentParser(
        prog='python -m systems.studies.variation',
        description='Adaptive against PID over the plant grid of '
                    'systems.studies.variation; writes a Markdown table.')
    parser.add_argument('--out', default='docs/parameter_variation.md',
                        help='table file (default: %(default)s)')
    parser.add_argument('--workers', type=int, default=os.cpu_count(),
                        help='processes (default: all cores; 0: run in '
                             'this process)')
    parser.add_argument('--store', default=None,
                        help='a sweep store (SQLite file) to keep the runs '
                             'in: a second call resumes or rereads them')
    args = parser.parse_args(argv)
    if args.workers < 0:
        parser.error(f"--workers must be 0 or more, got {args.workers}")
    if args.workers == 0:
        records = run_study(progress=True, store=args.store)
    else:
        with ProcessPoolExecutor(args.workers) as executor:
            records = run_study(executor=executor, progress=True,
                                store=args.store)
    table = study_table(records)
    with open(args.out, 'w') as file:
        file.write(table + '\n')
    print(table)


if __name__ == '__main__':
    main()
