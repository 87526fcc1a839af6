"""The cache of generated modules cannot be turned against its user.

What runs is always the text the toolbox generates: a file in the cache
folder that is not exactly that text (planted, empty, cut short,
garbage) is replaced, never executed.  A folder another user owns, that
others may write to, or that cannot be written, is not used (one warning
names it) and the loop compiles without it.  Threads and processes that
ask for one new structure at once all get it, compiled once.

Each test makes a loop structure new to the process (a kernel module of
its own, see `new_loop`), so that it is compiled here and now, in a
temporary ``INTERLACED_CACHE``.
"""

import importlib
import os
import re
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
import uuid
import warnings

import numpy as np
import pytest

import blocks
import systems
from systems.simulation import compiled
from systems.simulation.routes import choose

from .conftest import scaled_difference

pytestmark = [pytest.mark.compiling, pytest.mark.skipif(
    compiled.unavailable() is not None,
    reason=f"compiled path unavailable: {compiled.unavailable()}")]

TIMEPTS, V = systems.setpoint_steps([0.0, 0.4], hold=1.0)
TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}


def _cache():
    from systems.simulation.compiled import cache
    return cache


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A fresh INTERLACED_CACHE; the warnings given so far forgotten."""
    path = tmp_path / 'cache'
    monkeypatch.setenv('INTERLACED_CACHE', str(path))
    monkeypatch.setattr(_cache(), '_warned', set())
    return path


def kernel_module(where):
    """A module of a P controller's kernel, new to this process.

    Its own name and its own constant (in a term that is zero: no
    constant folding takes it away) make the loop's structure new.
    """
    tag = uuid.uuid4().int % 10**12
    name = f"user_kernel_{tag}"
    (where / f"{name}.py").write_text(textwrap.dedent(f"""\
        def p_output(t, yr, theta, K):
            return (K * (yr - theta) + 0.0 * t * {tag}.0,)
        """))
    return name


def new_loop(tmp_path, monkeypatch):
    """A closed loop whose structure no test has compiled yet."""
    where = tmp_path / 'kernels'
    where.mkdir(exist_ok=True)
    monkeypatch.syspath_prepend(str(where))
    importlib.invalidate_caches()
    module = importlib.import_module(kernel_module(where))
    block = blocks.Block(blocks.Kernel(params=('K',), output=module.p_output),
                         inputs=['yr', 'theta'], outputs=['i_ref'],
                         params={'K': 8.0}, name='p_controller')
    return systems.closed_loop(block)


def module_path(loop, folder):
    from systems.simulation.compiled import codegen
    return folder / f"{_cache().PREFIX}{codegen.plan(loop).digest}.py"


def expected_text(loop):
    from systems.simulation.compiled import codegen
    return codegen.source(codegen.plan(loop))


def assert_right(loop):
    """The compiled run agrees with the numpy path's."""
    assert choose(loop, warn=False).path == 'compiled'
    got = systems.simulate(loop, TIMEPTS, V, solve_ivp_kwargs=TOLERANCES)
    numpy = systems.simulate(loop, TIMEPTS, V, path='numpy',
                             solve_ivp_kwargs=TOLERANCES)
    assert scaled_difference(numpy.states, got.states) < 1e-6


def generated(folder):
    return sorted(p.name for p in folder.glob(f"{_cache().PREFIX}*.py"))


def test_a_planted_module_is_not_run_but_replaced(folder, tmp_path,
                                                  monkeypatch):
    loop = new_loop(tmp_path, monkeypatch)
    marker = tmp_path / 'planted-code-ran'
    path = module_path(loop, folder)
    folder.mkdir(mode=0o700)
    path.write_text(f"import pathlib\npathlib.Path({str(marker)!r})"
                    ".write_text('ran')\n")
    assert_right(loop)
    assert not marker.exists()
    assert path.read_text() == expected_text(loop)


@pytest.mark.parametrize('damage', ['empty', 'truncated', 'garbage'])
def test_a_damaged_module_is_regenerated(damage, folder, tmp_path,
                                         monkeypatch):
    loop = new_loop(tmp_path, monkeypatch)
    path, text = module_path(loop, folder), expected_text(loop)
    folder.mkdir(mode=0o700)
    path.write_bytes({'empty': b'',
                      'truncated': text[:len(text) // 2].encode(),
                      'garbage': bytes(range(256)) * 8}[damage])
    assert_right(loop)
    assert path.read_text() == text


def test_a_folder_others_may_write_is_refused(folder, tmp_path,
                                              monkeypatch):
    folder.mkdir()
    folder.chmod(0o777)
    loop = new_loop(tmp_path, monkeypatch)
    with pytest.warns(UserWarning, match=re.escape(str(folder))):
        assert_right(loop)
    assert generated(folder) == []          # nothing written, nothing read
    with warnings.catch_warnings():
        warnings.simplefilter('error')      # warned once per folder
        assert _cache().cache_folder() is None


@pytest.mark.skipif(not hasattr(os, 'getuid') or os.getuid() != 0,
                    reason="giving a folder to another user takes root")
def test_a_folder_another_user_owns_is_refused(folder):
    folder.mkdir(mode=0o700)
    os.chown(folder, os.getuid() + 4242, -1)
    with pytest.warns(UserWarning, match='owned by another user'):
        assert _cache().cache_folder() is None


@pytest.mark.skipif(not hasattr(os, 'getuid') or os.getuid() != 0,
                    reason="giving a file to another user takes root")
def test_a_file_another_user_left_in_it_is_refused(folder):
    """numba's cache files are pickles: one left by another user while
    the folder was open to others is never loaded."""
    (folder / '__pycache__').mkdir(parents=True)
    folder.chmod(0o700)
    planted = folder / '__pycache__' / f"{_cache().PREFIX}0a1b.rhs-9.nbc"
    planted.write_bytes(b'a pickle')
    os.chown(planted, os.getuid() + 4242, -1)
    with pytest.warns(UserWarning, match=re.escape(planted.name)):
        assert _cache().cache_folder() is None


def test_its_pycache_must_be_private_too(folder):
    (folder / '__pycache__').mkdir(parents=True)
    folder.chmod(0o700)
    (folder / '__pycache__').chmod(0o777)
    with pytest.warns(UserWarning, match='__pycache__'):
        assert _cache().cache_folder() is None


def test_an_unwritable_folder_warns_once_and_the_run_goes_on(
        tmp_path, monkeypatch):
    (tmp_path / 'file').write_text('a file, not a folder')
    where = tmp_path / 'file' / 'cache'       # mkdir fails, even for root
    monkeypatch.setenv('INTERLACED_CACHE', str(where))
    monkeypatch.setattr(_cache(), '_warned', set())
    loop = new_loop(tmp_path, monkeypatch)
    with pytest.warns(UserWarning, match=re.escape(str(where))) as record:
        assert_right(loop)
    assert len([w for w in record if str(where) in str(w.message)]) == 1
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        assert _cache().cache_folder() is None


def test_a_module_that_cannot_be_written_warns_and_the_run_goes_on(
        folder, tmp_path, monkeypatch):
    loop = new_loop(tmp_path, monkeypatch)
    module_path(loop, folder).mkdir(parents=True)   # a folder in its place
    folder.chmod(0o700)
    with pytest.warns(UserWarning, match='cannot be written'):
        assert_right(loop)


def test_without_a_home_folder_the_cache_is_private_in_the_temp_folder(
        tmp_path, monkeypatch):
    (tmp_path / 'file').write_text('')
    monkeypatch.delenv('INTERLACED_CACHE', raising=False)
    monkeypatch.setenv('HOME', str(tmp_path / 'file'))
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path / 'tmp'))
    (tmp_path / 'tmp').mkdir()
    got = _cache().cache_folder()
    assert got.parent == tmp_path / 'tmp'
    assert got.name == f"interlaced-cache-{os.getuid()}"     # per user
    assert got.stat().st_mode & 0o077 == 0                    # 0700


def test_two_threads_compiling_one_new_structure_both_succeed(
        folder, tmp_path, monkeypatch):
    loop = new_loop(tmp_path, monkeypatch)
    start, results, errors = threading.Barrier(2), [], []

    def simulate():
        start.wait()
        try:
            results.append(systems.simulate(loop, TIMEPTS, V).states)
        except Exception as error:          # reported below, by the test
            errors.append(error)

    threads = [threading.Thread(target=simulate) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    np.testing.assert_array_equal(results[0], results[1])
    assert generated(folder) == [module_path(loop, folder).name]


_SCRIPT = """\
import blocks, systems
from systems.simulation import compiled
from {module} import p_output
block = blocks.Block(blocks.Kernel(params=('K',), output=p_output),
                     inputs=['yr', 'theta'], outputs=['i_ref'],
                     params={{'K': 8.0}}, name='p_controller')
loop = systems.closed_loop(block)
assert systems.simulation.routes.choose(loop, warn=False).path == 'compiled'
timepts, v = systems.setpoint_steps([0.0, 0.4], hold=1.0)
print(repr(systems.simulate(loop, timepts, v).states[:, -1].tolist()))
print(compiled.compile_kernels(loop).module.rhs.cache_hits)  # from numba's
"""


@pytest.mark.slow
def test_two_processes_compiling_one_structure_make_one_module(
        folder, tmp_path):
    where = tmp_path / 'kernels'
    where.mkdir()
    script = tmp_path / 'run.py'
    script.write_text(_SCRIPT.format(module=kernel_module(where)))
    env = {**os.environ, 'INTERLACED_CACHE': str(folder),
           'PYTHONPATH': os.pathsep.join([str(where), *sys.path])}
    runs = [subprocess.Popen([sys.executable, str(script)], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True) for _ in range(2)]
    outcomes = [run.communicate(timeout=600) for run in runs]
    for run, (_, err) in zip(runs, outcomes, strict=True):
        assert run.returncode == 0, err
    (states, hits), (other, more) = (out.splitlines()[-2:]
                                     for out, _ in outcomes)
    assert states == other
    assert sorted([hits, more]) == ['0', '1']   # compiled once, then loaded
    assert len(generated(folder)) == 1


def test_leftovers_are_removed_and_clear_cache_empties_the_folder(
        folder, tmp_path, monkeypatch):
    loop = new_loop(tmp_path, monkeypatch)
    stem = module_path(loop, folder).stem
    folder.mkdir(mode=0o700)
    killed = folder / f"{stem}.x1y2.tmp"          # its writer was killed
    stale = folder / f"{_cache().PREFIX}0123.abcd.tmp"
    busy = folder / f"{_cache().PREFIX}4567.efgh.tmp"   # being written
    for path in (killed, stale, busy):
        path.write_text('half a modu')
    old = time.time() - 3600
    os.utime(stale, (old, old))
    mine = folder / 'notes.txt'                     # not the toolbox's
    mine.write_text('kept')
    assert_right(loop)
    assert not killed.exists() and not stale.exists() and busy.exists()
    assert generated(folder) == [f"{stem}.py"]
    assert any((folder / '__pycache__').glob(f"{stem}*.nbi"))   # numba's
    assert compiled.clear_cache() > 0
    assert sorted(p.name for p in folder.rglob('*') if p.is_file()) == [
        'notes.txt']
