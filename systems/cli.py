"""The ``interlaced`` command: the seed paper's simulation section.

``interlaced [--out DIR] [--estimates {half,nominal}]`` simulates the
paper-style scenario (set-points `PAPER_SETPOINTS`, each held `PAPER_HOLD`
seconds) with the adaptive loop, the same loop with an ideal current and
the PID baseline, writes the eight figures of `systems.figures` as PNG
files and prints a table of tracking metrics.  `run_paper_scenario` and
`metrics_table` are the reusable parts (notebooks call them).
"""

import argparse
import math
import pathlib

import numpy as np

from .loops import adaptive_loop, pid_loop
from .metrics import SETTLING_BAND, metrics, move_metrics, split_moves
from .parameters import NOMINAL_PLANT
from .scenarios import PAPER_HOLD, PAPER_SETPOINTS, setpoint_steps
from .simulation import DEFAULT_SOLVER, DEFAULT_TOLERANCES, simulate

__all__ = ['main', 'run_paper_scenario', 'initial_estimates',
           'metrics_table', 'ESTIMATE_CHOICES']

#: Choices of ``--estimates``: initial estimates at half the true ``a1, a2,
#: b0`` (so that the adaptive law has something to do), or the true values.
ESTIMATE_CHOICES = ('half', 'nominal')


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


def run_paper_scenario(estimates='half', *, setpoints=PAPER_SETPOINTS,
                       hold=PAPER_HOLD):
    """Simulate the paper scenario with the three loops, once each.

    The nominal plant and gains, solver `DEFAULT_SOLVER` with
    `DEFAULT_TOLERANCES`, responses every 5 ms.

    Parameters
    ----------
    estimates : {'half', 'nominal'}, optional
        Initial estimates of the adaptive loops; see `initial_estimates`.
    setpoints : sequence of float, optional
        Desired angles [rad], each held for `hold` seconds.
    hold : float, optional
        Time at each set-point [s], a multiple of 5 ms.

    Returns
    -------
    dict
        ``'adaptive'``: `adaptive_loop()` (motor and PI current loop);
        ``'pid'``: `pid_loop()`; ``'adaptive_ideal'``:
        `adaptive_loop(ideal_current=True)`.  The keys match the arguments
        of `systems.figures.paper_figures`.
    """
    timepts, v = setpoint_steps(setpoints, hold)
    start = initial_estimates(estimates)
    return {
        'adaptive': simulate(adaptive_loop(), timepts, v, estimates=start),
        'pid': simulate(pid_loop(), timepts, v),
        'adaptive_ideal': simulate(adaptive_loop(ideal_current=True),
                                   timepts, v, estimates=start),
    }


def _move_labels(pieces):
    labels = []
    for piece in pieces:
        v = np.asarray(piece.inputs['v'])
        origin = piece.outputs['theta'][0] if v[0] == v[-1] else v[0]
        labels.append(f'{origin:g} -> {v[-1]:g} rad')
    return labels


def _cell(value, fmt):
    if math.isnan(value):
        return 'n/a'
    if math.isinf(value):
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

    width = max(12, max(len(name) for name in responses) + 2)
    header = f"{'metric':<44}" + ''.join(f'{name:>{width}}'
                                         for name in responses)
    lines = [header, '-' * len(header)]
    for label, key, fmt in rows:
        cells = '' if key is None else ''.join(
            f'{_cell(whole[name][key], fmt):>{width}}' for name in responses)
        lines.append(f'{label:<44}{cells}'.rstrip())
    for title, key, fmt in per_move:
        lines.append(title)
        for k, move in enumerate(move_labels):
            cells = ''.join(f'{_cell(moves[name][k][key], fmt):>{width}}'
                            for name in responses)
            lines.append(f'{"  move " + str(k + 1) + ": " + move:<44}{cells}')
    return '\n'.join(lines)


def _parser():
    parser = argparse.ArgumentParser(
        prog='interlaced',
        description=(
            "Reproduce the simulation section of the seed paper: the "
            "observer-based adaptive controller (interlaced design) of a "
            "DC-motor-driven single-link arm, next to a PID baseline. "
            "Set-points "
            + ', '.join(f'{v:g}' for v in PAPER_SETPOINTS)
            + f" rad, {PAPER_HOLD:g} s each; nominal plant and gains. "
            "Writes eight PNG figures (1 tracking, 2 tracking error, "
            "3 armature current, 4 motor voltage, 5 observer error eps2, "
            "6 parameter estimates, 7 adaptive vs PID, 8 Lyapunov "
            "function V2 with and without an ideal current loop) and "
            "prints a table of tracking metrics for both loops."),
        epilog="Takes about 10 s (three simulations, LSODA, rtol 1e-8).")
    parser.add_argument(
        '--out', metavar='DIR', type=pathlib.Path,
        default=pathlib.Path('figures'),
        help="folder for the PNG files, created if missing "
             "(default: figures)")
    parser.add_argument(
        '--estimates', choices=ESTIMATE_CHOICES, default='half',
        help="initial parameter estimates of the adaptive law: 'half' "
             "starts a1, a2, b0 at half their true values (default), "
             "'nominal' at the true values; p = 1/b0 of the estimate")
    return parser


def main(argv=None):
    """Run the ``interlaced`` command.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success (argparse exits with 2 on a bad option).
    """
    args = _parser().parse_args(argv)
    # Headless: select Agg before any figure exists.
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from .figures import paper_figures

    tolerances = ', '.join(f'{k} {v:g}' for k, v in DEFAULT_TOLERANCES.items())
    print(f"Simulating set-points "
          f"{', '.join(f'{v:g}' for v in PAPER_SETPOINTS)} rad, "
          f"{PAPER_HOLD:g} s each, initial estimates '{args.estimates}' "
          f"(solver {DEFAULT_SOLVER}, {tolerances}) ...", flush=True)
    responses = run_paper_scenario(args.estimates)

    args.out.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, fig in paper_figures(**responses).items():
        path = args.out / f'{stem}.png'
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)

    print()
    print(metrics_table({'adaptive': responses['adaptive'],
                         'PID': responses['pid']}))
    print()
    print(f"Wrote {len(written)} figures to {args.out.resolve()}:")
    for path in written:
        print(f"  {path}")
    return 0
