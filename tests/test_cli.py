"""The ``interlaced`` command and the scenario helpers it is built from.

The full command (three simulations, about 10 s) runs once, in-process,
in a module fixture; the other tests use short scenarios.
"""

import contextlib
import io
import shutil
import subprocess
from importlib.metadata import entry_points

import matplotlib.image
import numpy as np
import pytest

from systems import NOMINAL_PLANT, metrics
from systems.cli import (
    initial_estimates,
    main,
    metrics_table,
    run_paper_scenario,
)
from systems.figures import FIGURE_NAMES
from systems.metrics import split_moves

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def cli_run(tmp_path_factory):
    """Output folder, printed text and return code of one full run."""
    out = tmp_path_factory.mktemp('figures') / 'nested'
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(['--out', str(out)])
    return out, printed.getvalue(), code


@pytest.fixture(scope='module')
def short():
    """The three loops on two short moves (about 2 s to simulate)."""
    return run_paper_scenario(setpoints=(1.0, -0.5), hold=2.0)


def run_parser(argv, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    return exit_info.value.code, capsys.readouterr()


def test_cli_writes_the_eight_figures(cli_run):
    out, printed, code = cli_run
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f'{stem}.png' for stem in FIGURE_NAMES)
    for stem in FIGURE_NAMES:
        path = out / f'{stem}.png'
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        image = matplotlib.image.imread(path)
        assert image.shape[0] > 300 and image.shape[1] > 600
        # Not a blank canvas: lines and text cover part of the white.
        drawn = np.mean(np.any(image[..., :3] < 0.9, axis=-1))
        assert 0.01 < drawn < 0.5
        assert str(path) in printed, 'each written file is printed'


def test_cli_prints_a_table_for_both_loops(cli_run):
    _, printed, _ = cli_run
    header = next(line for line in printed.splitlines()
                  if line.startswith('metric'))
    assert header.split()[1:] == ['adaptive', 'PID']
    for row in ('IAE', 'largest |theta - yr|', 'settling time',
                'overshoot', 'peak current', 'peak voltage'):
        assert row in printed
    moves = [line for line in printed.splitlines()
             if line.strip().startswith('move ')]
    # Four set-points: four moves, each with a settling time and overshoot.
    assert len(moves) == 8
    for line in moves:
        adaptive, pid = (float(cell) for cell in line.split()[-2:])
        assert adaptive >= 0 and pid >= 0
    assert 'LSODA' in printed and 'rtol' in printed


def test_help_explains_the_options(capsys):
    code, captured = run_parser(['--help'], capsys)
    assert code == 0
    for text in ('--out', '--estimates', 'half', 'nominal', 'PNG', 'PID'):
        assert text in captured.out


@pytest.mark.parametrize('argv', [['--bogus'], ['--estimates', 'double'],
                                  ['--out']])
def test_bad_options_are_refused(argv, capsys):
    code, captured = run_parser(argv, capsys)
    assert code == 2
    assert 'error' in captured.err


def test_console_script_is_main():
    script, = entry_points(group='console_scripts', name='interlaced')
    assert script.load() is main


@pytest.mark.skipif(shutil.which('interlaced') is None,
                    reason='console script not installed')
def test_console_script_help_runs():
    result = subprocess.run(['interlaced', '--help'], capture_output=True,
                            text=True, timeout=120, check=False)
    assert result.returncode == 0 and '--out' in result.stdout


def test_initial_estimates():
    half = initial_estimates('half')
    for key in ('a1', 'a2', 'b0'):
        assert half[key] == pytest.approx(NOMINAL_PLANT[key] / 2)
    assert half['p'] == pytest.approx(1 / half['b0'])
    nominal = initial_estimates('nominal')
    assert nominal['b0'] == pytest.approx(NOMINAL_PLANT['b0'])
    assert nominal['p'] == pytest.approx(1 / NOMINAL_PLANT['b0'])
    with pytest.raises(ValueError, match='half'):
        initial_estimates('quarter')


def test_scenario_starts_the_adaptive_loops_at_the_estimates(short):
    assert set(short) == {'adaptive', 'pid', 'adaptive_ideal'}
    start = initial_estimates('half')
    for name in ('adaptive', 'adaptive_ideal'):
        outputs = short[name].outputs
        for key in ('a1', 'a2', 'b0', 'p'):
            assert outputs[f'{key}_hat'][0] == pytest.approx(start[key])
    assert 'u' not in short['adaptive_ideal'].output_labels
    assert 'u' in short['pid'].output_labels
    np.testing.assert_array_equal(short['pid'].time, short['adaptive'].time)


def test_split_moves_cuts_at_each_step(short):
    resp = short['adaptive']
    pieces = split_moves(resp)
    assert len(pieces) == 2
    first, second = pieces
    assert first.time[0] == resp.time[0]
    assert second.time[-1] == resp.time[-1]
    # The second piece starts on the last sample of the first set-point.
    assert first.time[-1] == second.time[0]
    assert second.inputs['v'][0] == 1.0
    assert np.all(second.inputs['v'][1:] == -0.5)
    np.testing.assert_array_equal(
        second.outputs['theta'],
        resp.outputs['theta'][-second.time.size:])


def test_metrics_table_reports_systems_metrics(short):
    pair = {'adaptive': short['adaptive'], 'PID': short['pid']}
    table = metrics_table(pair)
    rows = {line[:44].strip(): line[44:].split()
            for line in table.splitlines()[2:]}
    whole = {name: metrics(resp) for name, resp in pair.items()}
    assert rows['IAE, integral of |theta - yr| [rad s]'] == [
        f"{whole[name]['iae']:.4f}" for name in pair]
    assert rows['peak voltage |u| [V]'] == [
        f"{whole[name]['peak_voltage']:.1f}" for name in pair]
    last_move = {name: metrics(split_moves(resp)[-1])
                 for name, resp in pair.items()}
    lines = table.splitlines()
    below = lines[next(k for k, line in enumerate(lines)
                       if line.startswith('settling time')) + 1:]
    settling = next(line for line in below
                    if line.strip().startswith('move 2'))[44:].split()
    assert settling == [f"{last_move[name]['settling_time']:.2f}"
                        for name in pair]
    # The last move measured on its own is the last move of the record.
    assert last_move['PID']['settling_time'] == pytest.approx(
        whole['PID']['settling_time'], abs=1e-9)


def test_metrics_table_without_voltage_says_so(short):
    table = metrics_table({'ideal': short['adaptive_ideal']})
    assert 'n/a' in table
