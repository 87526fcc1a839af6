"""The ``interlaced`` command and the scenario helpers it is built from.

The full command (three simulations and a resolved step) runs once,
in-process, in a module fixture; the other runs use one short move.
"""

import contextlib
import csv
import io
import os
import re
import shutil
import subprocess
import sys
from importlib.metadata import entry_points, version

import matplotlib.image
import numpy as np
import pytest

import blocks
import systems
import systems.cli
from systems import NOMINAL_PLANT, metrics
from systems.analysis.metrics import identity_residual, split_moves
from systems.cli import csv_files, main
from systems.figures import FIGURE_NAMES
from systems.loops.signals import SIGNALS
from systems.simulation.routes import choose
from systems.studies.paper import (
    PaperRuns,
    initial_estimates,
    metrics_table,
    run_paper_scenario,
    units_path,
    write_response_csv,
)

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
SHORT = ['--setpoints', '0.5', '--hold', '0.25']
CSV_STEMS = ('adaptive', 'pid', 'adaptive_ideal_current',
             'adaptive_step_detail')


def run_main(argv):
    """Return code, standard output and standard error of one run."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope='module')
def cli_run(tmp_path_factory):
    """Output folder, printed text and return code of one full run."""
    out = tmp_path_factory.mktemp('figures') / 'nested'
    code, printed, _ = run_main(['--out', str(out)])
    return out, printed, code


@pytest.fixture(scope='module')
def short():
    """The three loops on two short moves."""
    return run_paper_scenario(setpoints=(1.0, -0.5), hold=2.0)


def run_parser(argv, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    return exit_info.value.code, capsys.readouterr()


def test_cli_writes_the_eight_figures_and_the_csv_files(cli_run):
    out, printed, code = cli_run
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f'{stem}.png' for stem in FIGURE_NAMES]
        + [f'{stem}.csv' for stem in CSV_STEMS]
        + [f'{stem}.units.csv' for stem in CSV_STEMS])
    for stem in FIGURE_NAMES:
        path = out / f'{stem}.png'
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        image = matplotlib.image.imread(path)
        assert image.shape[0] > 300 and image.shape[1] > 600
        # Not a blank canvas: lines and text cover part of the white.
        drawn = np.mean(np.any(image[..., :3] < 0.9, axis=-1))
        assert 0.01 < drawn < 0.5
        assert str(path) in printed, 'each written file is printed'


def test_cli_csv_holds_the_responses(cli_run):
    out, _, _ = cli_run
    runs = run_paper_scenario()
    for stem, resp in csv_files(runs).items():
        with open(out / f'{stem}.csv', newline='') as file:
            rows = list(csv.reader(file))
        header, data = rows[0], np.array(rows[1:], dtype=float)
        assert header == ['time', *resp.input_labels, *(
            SIGNALS[label].column for label in resp.output_labels)]
        assert data.shape == (resp.time.size, len(header))
        np.testing.assert_array_equal(data[:, 0], resp.time)
        np.testing.assert_allclose(
            data[:, header.index('theta')], resp.outputs['theta'],
            rtol=1e-9, atol=1e-12)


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
    assert 'rtol' in printed and 'atol' in printed


def test_cli_prints_a_progress_line_per_simulation(cli_run):
    _, printed, _ = cli_run
    progress = [line for line in printed.splitlines()
                if line.startswith('  ') and line.rstrip().endswith(
                    (' s', ' ms')) and ' ... ' in line]
    assert len(progress) == 4
    assert any('PID' in line for line in progress)
    assert any('ideal current' in line for line in progress)
    # Each simulation names the solver and path it runs on.
    route = choose(systems.pid_loop())
    pid_line, = (line for line in progress if 'PID' in line)
    assert f'[{route.method}, {route.path} path]' in pid_line


def test_help_explains_the_options(capsys):
    code, captured = run_parser(['--help'], capsys)
    assert code == 0
    for text in ('--out', '--estimates', 'half', 'nominal', '--setpoints',
                 '--hold', '--format', 'PDF', 'SVG', 'CSV', '--version',
                 'PID'):
        assert text in captured.out


def test_version(capsys):
    code, captured = run_parser(['--version'], capsys)
    assert code == 0
    assert captured.out.startswith(f"interlaced {version('interlaced')}")


@pytest.mark.parametrize('fmt, signature', [('pdf', b'%PDF'),
                                            ('svg', b'<?xml')])
def test_format_writes_that_kind_of_file(tmp_path, fmt, signature):
    code, _, _ = run_main(['--out', str(tmp_path), '--format', fmt, *SHORT])
    assert code == 0
    for stem in FIGURE_NAMES:
        assert (tmp_path / f'{stem}.{fmt}').read_bytes().startswith(
            signature)
    assert not list(tmp_path.glob('*.png'))


def test_setpoints_and_hold_are_options(tmp_path):
    code, printed, _ = run_main(['--out', str(tmp_path), '--setpoints',
                                 '0.5', '-0.25', '--hold', '0.5'])
    assert code == 0
    assert 'set-points 0.5, -0.25 rad, 0.5 s each' in printed
    with open(tmp_path / 'pid.csv', newline='') as file:
        rows = list(csv.reader(file))
    data = np.array(rows[1:], dtype=float)
    v = data[:, rows[0].index('v')]
    assert data[-1, 0] == pytest.approx(1.0)
    assert v[0] == 0.5 and v[-1] == -0.25
    moves = [line for line in printed.splitlines()
             if line.strip().startswith('move ')]
    assert len(moves) == 4                # two moves, two metrics each


@pytest.mark.parametrize('argv', [['--bogus'], ['--estimates', 'double'],
                                  ['--out'], ['--format', 'jpeg'],
                                  ['--hold', '0'], ['--hold', '0.0042'],
                                  ['--setpoints', 'nan'], ['--setpoints']])
def test_bad_options_are_refused(argv, capsys, tmp_path):
    out = tmp_path / 'figures'
    with pytest.raises(SystemExit) as exit_info:
        code = main(['--out', str(out), *argv])
        raise SystemExit(code)
    captured = capsys.readouterr()
    assert exit_info.value.code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('interlaced: error:')
    assert not out.exists()


@pytest.mark.parametrize('argv, option', [
    (['--setpoints', '200'], '--setpoints 200'),
    (['--setpoints', '1', '-100'], '--setpoints -100'),
    (['--hold', '1e9'], '--hold 1e+09'),
    (['--setpoints', '1', '--hold', '1e6'], '--hold 1e+06')])
def test_values_no_run_can_take_are_refused_in_one_line(
        argv, option, tmp_path, no_simulation):
    out = tmp_path / 'figures'
    code, printed, err = run_main(['--out', str(out), *argv])
    assert code == 2 and printed == ''
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith(f'interlaced: error: {option}:')
    assert not out.exists()


def test_the_angle_bound_is_the_arm_blocks_declared_one():
    loop = systems.adaptive_loop()
    bound, = (blocks.declaration(block).state_bounds['theta']
              for block in loop.syslist
              if 'theta' in blocks.declaration(block).state_bounds)
    assert systems.cli.set_point_problem([bound * 0.999], loop) is None
    assert f'{bound:g} rad' in systems.cli.set_point_problem([-bound], loop)


def test_grid_problem_counts_samples_signals_and_bytes():
    loops = [systems.pid_loop()]
    signals = sum(loop.nstates + loop.noutputs + loop.ninputs
                  for loop in loops)
    samples = 2 * 1.0 / 0.005 + 1
    needed = samples * signals * systems.cli.GRID_BYTES_PER_SIGNAL
    assert systems.cli.grid_problem([1, 2], 1.0, needed, loops) is None
    assert '--hold 1' in systems.cli.grid_problem([1, 2], 1.0, needed - 1,
                                                  loops)


def test_a_run_that_fails_ends_in_one_line_and_makes_no_folder(tmp_path):
    # 50 rad is within the arm's bound, but the move asks the motor for
    # more than its declared 1 kA from the half estimates.
    out = tmp_path / 'figures'
    code, printed, err = run_main(['--out', str(out), '--setpoints', '50'])
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith('interlaced: error: the simulation with '
                               '--setpoints 50 ')
    assert 'DivergenceError' in lines[0] and 'Traceback' not in err
    assert not out.exists()


def test_memory_error_of_a_run_ends_in_one_line(tmp_path, monkeypatch):
    def exhausted(*args, **kwargs):
        raise MemoryError('Unable to allocate 1.00 TiB')
    monkeypatch.setattr(systems.studies.paper, 'run_paper_scenario', exhausted)
    out = tmp_path / 'figures'
    code, _, err = run_main(['--out', str(out), *SHORT])
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and 'MemoryError' in lines[0]
    assert not out.exists()


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if the command gets as far as simulating."""
    def refuse(*args, **kwargs):
        raise AssertionError('simulated before checking --out')
    monkeypatch.setattr(systems.studies.paper, 'run_paper_scenario', refuse)


def check_refused(argv):
    code, printed, err = run_main(argv)
    assert code == 2
    assert printed == ''
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('interlaced: error: --out')
    assert 'Traceback' not in err
    return lines[0]


def test_an_out_folder_checked_is_not_left_behind(tmp_path):
    # The check makes the folders to try them and removes them again.
    out = tmp_path / 'a' / 'b'
    assert systems.cli._unusable_folder(out) is None
    assert not (tmp_path / 'a').exists()


def test_a_file_as_out_is_refused_before_simulating(tmp_path,
                                                    no_simulation):
    path = tmp_path / 'figures.png'
    path.write_text('not a folder')
    assert 'is a file' in check_refused(['--out', str(path)])
    assert 'not a directory' in check_refused(
        ['--out', str(path / 'below')]).lower()


@pytest.mark.skipif(not os.path.isdir('/proc/self'),
                    reason='needs /proc, where nothing can be created')
def test_an_unwritable_out_is_refused_before_simulating(no_simulation):
    # /proc refuses new folders even to root (who may write anywhere else).
    assert 'cannot write' in check_refused(['--out', '/proc/interlaced'])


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
    assert isinstance(short, PaperRuns)
    start = initial_estimates('half')
    for resp in (short.adaptive, short.adaptive_ideal):
        for key in ('a1', 'a2', 'b0', 'p'):
            assert resp.outputs[f'{key}_hat'][0] == pytest.approx(start[key])
    assert 'u' not in short.adaptive_ideal.output_labels
    assert 'u' in short.pid.output_labels
    np.testing.assert_array_equal(short.pid.time, short.adaptive.time)
    assert short.step_detail.step_time == pytest.approx(2.0)


def test_split_moves_cuts_at_each_step(short):
    resp = short.adaptive
    pieces = split_moves(resp)
    assert len(pieces) == 2
    first, second = pieces
    assert first.time[0] == resp.time[0]
    assert second.time[-1] == resp.time[-1]
    # The set-point is given as steps: the second piece starts at the
    # step's instant, the first ends on the sample before it.
    dt = resp.time[1] - resp.time[0]
    assert second.time[0] == pytest.approx(first.time[-1] + dt)
    assert np.all(first.inputs['v'] == 1.0)
    assert np.all(second.inputs['v'] == -0.5)
    np.testing.assert_array_equal(
        second.outputs['theta'],
        resp.outputs['theta'][-second.time.size:])


def test_split_moves_cuts_a_ramp_on_its_first_sample():
    """Given as samples, a step is a ramp between two of them: the second
    piece starts on the ramp's first sample, the last of the first
    set-point (the piece's last move is then the ramp)."""
    t, v = systems.setpoint_steps([1.0, -0.5], 0.5)
    resp = systems.simulate(systems.pid_loop(), t, np.asarray(v))
    first, second = split_moves(resp)
    assert first.time[-1] == second.time[0]
    assert second.inputs['v'][0] == 1.0
    assert np.all(second.inputs['v'][1:] == -0.5)


def test_metrics_table_reports_systems_metrics(short):
    pair = {'adaptive': short.adaptive, 'PID': short.pid}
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


def table_cells(table):
    """Heading -> the cells under it, row by row, as a reader splits
    them: at two spaces or more, each cell ending under its heading."""
    header, _, *lines = table.splitlines()
    names = re.split(r' {2,}', header.strip())[1:]
    ends = [header.index(name) + len(name) for name in names]
    columns = {name: [] for name in names}
    for line in lines:
        parts = re.split(r' {2,}', line.strip())
        if len(parts) == 1:                     # a heading of rows
            continue
        assert len(parts) == 1 + len(names), f'cells run together: {line!r}'
        for name, end, cell in zip(names, ends, parts[1:],
                                   strict=True):
            assert line[:end].endswith(cell), f'{cell!r} not under {name!r}'
            columns[name].append(cell)
    return columns


@pytest.mark.parametrize('names', [
    ('adaptive', 'PID'), ('a', 'b'),
    ('adaptive with a long name for its column', 'PID')])
def test_metrics_table_keeps_cells_apart_at_every_width(short, names):
    responses = dict(zip(names, (short.adaptive, short.pid), strict=True))
    columns = table_cells(metrics_table(responses))
    assert list(columns) == list(names)
    assert all(len(cells) == 8 for cells in columns.values())


def test_cells_that_did_not_settle_stand_apart(tmp_path):
    """The command of issue 27: neither loop settles within its moves."""
    code, printed, _ = run_main(['--setpoints', '-1', '0.5', '--hold', '1',
                                 '--out', str(tmp_path)])
    assert code == 0
    lines = printed.splitlines()
    start = next(k for k, line in enumerate(lines)
                 if line.startswith('metric'))
    table = '\n'.join(lines[start:lines.index('', start)])
    columns = table_cells(table)
    assert list(columns) == ['adaptive', 'PID']
    assert columns['adaptive'].count('not settled') >= 1
    assert columns['PID'].count('not settled') >= 1


def test_metrics_table_without_voltage_says_so(short):
    table = metrics_table({'ideal': short.adaptive_ideal})
    assert 'n/a' in table


def test_response_csv_refuses_a_name_in_both_inputs_and_outputs(
        short, tmp_path):
    resp = short.pid
    clash = type(resp)(resp.time, resp.outputs, None, resp.inputs,
                       output_labels=['v', *resp.output_labels[1:]],
                       input_labels=['v'])
    with pytest.raises(ValueError, match="'v'"):
        write_response_csv(clash, tmp_path / 'clash.csv')


def test_csv_names_the_lyapunov_function_and_gives_every_unit(cli_run):
    out, _, _ = cli_run
    for stem in CSV_STEMS:
        data = np.genfromtxt(out / f'{stem}.csv', delimiter=',',
                             names=True)
        with open(out / f'{stem}.units.csv', newline='') as file:
            units = list(csv.DictReader(file))
        # One row per column, in order, each with its unit or a reason.
        assert [row['column'] for row in units] == list(data.dtype.names)
        assert all(row['meaning'] for row in units)
        assert 'V' not in data.dtype.names
        by_name = {row['column']: row['unit'] for row in units}
        assert by_name['time'] == 's' and by_name['theta'] == 'rad'
        if 'u' in by_name:
            assert by_name['u'] == 'V'
        if stem != 'pid':
            assert 'V2_lyapunov' in data.dtype.names
            assert by_name['V2_lyapunov'] != 'V'
        # Numbers only: numpy reads every cell as a float.
        assert np.all(np.isfinite(data.view((float, len(units)))))


def test_response_csv_side_file_for_an_unknown_signal(short, tmp_path):
    resp = short.pid
    renamed = type(resp)(resp.time, resp.outputs, None, resp.inputs,
                         output_labels=['my_angle', *resp.output_labels[1:]],
                         input_labels=['v'])
    path = tmp_path / 'mine.csv'
    headings = write_response_csv(renamed, path)
    assert headings[2] == 'my_angle'
    with open(units_path(path), newline='') as file:
        row = list(csv.DictReader(file))[2]
    assert row == {'column': 'my_angle', 'unit': '',
                   'meaning': 'no unit declared'}


def test_cli_prints_the_identity_residual_of_its_runs(cli_run):
    _, printed, _ = cli_run
    runs = run_paper_scenario()
    line, = (line for line in printed.splitlines()
             if line.startswith('Lyapunov identity'))
    ideal = identity_residual(runs.adaptive_ideal)
    real = identity_residual(runs.adaptive)
    assert f'{ideal:.2g} with an ideal current' in line
    assert f'{real:.2g} through the PI current loop' in line
    # The design's identity holds to the solver's accuracy with an ideal
    # current (the bound of tests/test_lyapunov.py), not through the loop.
    assert ideal < 100 * systems.DEFAULT_TOLERANCES['rtol'] < real


def test_nominal_estimates_print_the_absolute_identity_residual(tmp_path):
    code, printed, err = run_main(['--out', str(tmp_path), '--estimates',
                                   'nominal', *SHORT])
    assert code == 0 and 'Warning' not in err
    line, = (line for line in printed.splitlines()
             if line.startswith('Lyapunov identity'))
    assert 'V2(0) = 0' in line and 'inf' not in line and 'nan' not in line


@pytest.mark.parametrize('argv', [['--help'], ['--version'],
                                  ['--format', 'jpg'], ['--hold', 'x'],
                                  ['--colour']])
def test_the_command_reads_its_arguments_before_the_engine(argv):
    """--help, --version and a malformed option load no python-control,
    numba or matplotlib (their time: benchmarks/bench_startup.py)."""
    script = ("import sys\nfrom systems.cli import main\ntry:\n"
              f"    main({argv!r})\nexcept SystemExit:\n    pass\n"
              "print(sorted(m for m in ('control', 'numba', 'matplotlib', "
              "'scipy', 'sksundae') if m in sys.modules), file=sys.stderr)")
    done = subprocess.run([sys.executable, '-c', script], capture_output=True,
                          text=True, check=True)
    assert done.stderr.strip().splitlines()[-1] == '[]'
