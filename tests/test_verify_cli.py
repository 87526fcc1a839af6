"""``python -m systems.verify --loop module:function``: your loop's suite.

A user's module, written to a temporary folder that is the current
directory, builds its loop with `systems.pid_loop` (one loop over the
study's 21 variants takes about as long as starting Python).
"""

import importlib
import subprocess
import sys
import textwrap

import pytest

import systems
import systems.studies.drive_check as drive_check
from systems.requirements.kinds import peak

MODULE = 'my_controller'

SOURCE = '''
import systems

VALUE = 3


def make_loop():
    return systems.pid_loop(name='my_pid')


def tuned(kp):
    return systems.pid_loop()


def not_a_loop():
    return 42


def without_voltage():
    return systems.pid_loop(ideal_current=True)
'''


@pytest.fixture
def user_folder(tmp_path, monkeypatch):
    """The current directory, holding `MODULE` (imported afresh)."""
    (tmp_path / f'{MODULE}.py').write_text(textwrap.dedent(SOURCE))
    monkeypatch.chdir(tmp_path)
    sys.modules.pop(MODULE, None)
    yield tmp_path
    sys.modules.pop(MODULE, None)


def refusal(argv, capsys):
    """Exit code and standard error of a command that must stop."""
    with pytest.raises(SystemExit) as stop:
        drive_check.command(argv)
    return stop.value.code, capsys.readouterr().err


def test_python_m_systems_verify_checks_a_users_loop(user_folder):
    done = subprocess.run(
        [sys.executable, '-m', 'systems.verify', '--loop',
         f'{MODULE}:make_loop'], capture_output=True, text=True,
        cwd=user_folder)
    assert done.returncode == 1, done.stderr      # the PID fails some checks
    # Nothing on standard error but, where a slower route than the best
    # runs (INTERLACED_SUNDIALS=0 hides CVODE), its warning, given once.
    said = [line for line in done.stderr.splitlines() if line.strip()]
    assert all('SlowerRouteWarning' in line or line.startswith(' ')
               for line in said), done.stderr
    assert sum('SlowerRouteWarning' in line for line in said) <= 1
    out = done.stdout
    assert out.startswith('**') and '(1 loops x 21 variants x 5 ' in out
    assert f'| {MODULE}:make_loop | voltage <= 24 V |' in out
    assert 'FAILS' in out


def test_the_exit_code_is_0_when_every_check_passes(user_folder,
                                                    monkeypatch, capsys):
    monkeypatch.setattr(drive_check, 'drive_requirements',
                        lambda: {'current <= 100 A': peak('i', 100.0)})
    assert drive_check.command(
        ['--loop', f'{MODULE}:make_loop', '--resolution', '0']) == 0
    assert '**21 of 21 checks pass**' in capsys.readouterr().out


@pytest.mark.parametrize('spec, names', [
    (MODULE, [MODULE, 'module:function']),
    (':make_loop', ['module:function']),
    (f'{MODULE}:', ['module:function']),
    ('no_such_module:make_loop', ['no_such_module', 'current directory']),
    (f'{MODULE}.py:make_loop', ["module's name"]),
    (f'{MODULE}:no_such', ['no_such', 'make_loop, not_a_loop, tuned']),
    (f'{MODULE}:VALUE', ['not a function']),
    (f'{MODULE}:tuned', ['(kp)']),
    (f'{MODULE}:not_a_loop', ['42', 'InterconnectedSystem']),
    (f'{MODULE}:without_voltage', ["'u'"]),
])
def test_a_loop_that_cannot_be_checked_is_refused_in_one_line(
        user_folder, capsys, spec, names):
    code, err = refusal(['--loop', spec], capsys)
    assert code == 2
    line, = err.splitlines()
    assert line.startswith('python -m systems.verify: error: ')
    assert 'Traceback' not in err
    for name in names:
        assert name in line


def test_an_error_inside_the_users_module_is_the_users(user_folder):
    (user_folder / 'needs_more.py').write_text('import not_installed_here\n')
    sys.modules.pop('needs_more', None)
    with pytest.raises(ModuleNotFoundError) as error:
        drive_check.main(['--loop', 'needs_more:make_loop'])
    assert error.value.name == 'not_installed_here'


def test_the_command_leaves_the_face_its_function():
    assert callable(systems.verify)
    with pytest.raises(ImportError):
        importlib.import_module('systems.verify')
    assert systems.verify.__module__ == 'systems.requirements.verification'


def test_help_names_the_loop_option():
    done = subprocess.run([sys.executable, '-m', 'systems.verify', '--help'],
                          capture_output=True, text=True, check=True)
    assert done.stdout.startswith('usage: python -m systems.verify')
    assert '--loop MODULE:FUNCTION' in done.stdout
