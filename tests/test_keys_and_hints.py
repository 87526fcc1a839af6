"""Verdicts that cannot mislead (issue 26, part B): stable record keys,
errors that are themselves, hints that point the way.

Each case of the issue is a test that asserts what follows:

* record keys are a function of what computes a run: the same before and
  after a sweep on any executor (a process pool, threads, Dask, Ray) and
  in a fresh process, so the same sweep called again computes nothing,
  and a resume after a killed pool worker computes only what is missing,
  the store holding one record per run;
* an error a run raises reaches the caller as itself, from any executor;
  an unknown solver name is refused before the run, suggesting the
  closest; a kernel calling ``math`` is refused by the numpy path when it
  is built, naming the block and the call;
* hints name the way out: the user's ``Kp`` for ``Kpp``, prefixing your
  own block on a clash, how to name an unnamed ``ct.ss``'s output, a
  duplicate block name named once, ``change_time`` and its interval.
"""

import json
import math
import multiprocessing
import os
import pickle
import signal
import sqlite3
import subprocess
import sys
import threading
import warnings
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from math import cos
from pathlib import Path

import control as ct
import numpy as np
import pytest
import scipy.integrate._ivp.ivp as scipy_ivp

import blocks
import systems
from systems import IncompleteSweepError, load_records, sweep
from systems.errors import ScalarKernelError, UnknownNameError
from systems.simulation import compiled
from systems.simulation.numpy_path import numpy_loop
from systems.simulation.routes import registry
from systems.sweeps.fingerprint import loop_fingerprint
from systems.sweeps.tasks import portable, received

from .conftest import CALLS, counted

ROOT = Path(__file__).parents[1]
T, V = systems.setpoint_steps([0.5], hold=1.0)
VARIANTS = [{'kp': 20.0 + 2 * k} for k in range(4)]

needs_numba = pytest.mark.skipif(
    compiled.unavailable() is not None,
    reason=f"compiled path unavailable: {compiled.unavailable()}")


def p_output(t, yr, theta, K):
    return (K * (yr - theta),)


def controller(output=p_output, name='p_controller', params=None):
    """A user's P controller (a `blocks.Block` with a kernel)."""
    params = {'K': 8.0} if params is None else params
    return blocks.Block(blocks.Kernel(params=tuple(params), output=output),
                        inputs=['yr', 'theta'], outputs=['i_ref'],
                        params=params, name=name)


LOOPS = {'pid': systems.pid_loop(), 'mine': systems.closed_loop(controller())}


@pytest.fixture
def pristine(monkeypatch):
    """This process as if it had pickled none of the toolbox's objects yet
    (the issue's): pickling an instance the first time caches
    ``__slotnames__`` on its class, which changed every key."""
    for name, module in list(sys.modules.items()):
        if name.partition('.')[0] not in ('blocks', 'systems'):
            continue
        for value in list(vars(module).values()):
            if isinstance(value, type) and '__slotnames__' in vars(value):
                monkeypatch.delattr(value, '__slotnames__')


def _keys(path):
    with sqlite3.connect(path) as db:
        return [row[0] for row in db.execute(
            'SELECT key FROM members ORDER BY position')]


def _rows(path, table):
    with sqlite3.connect(path) as db:
        return db.execute(f'SELECT COUNT(*) FROM {table}').fetchone()[0]


# -- record keys -------------------------------------------------------------

class _Plain:
    """A user's class whose instances pickle by their ``__dict__``."""

    def __init__(self, gain):
        self.gain = gain


def test_pickling_an_instance_leaves_its_class_identity_as_it_was(
        monkeypatch):
    """The cause: `copyreg` caches ``__slotnames__`` on a class the first
    time one of its instances is pickled; that computes nothing."""
    cls = type('Fresh', (_Plain,), {'__module__': __name__})
    monkeypatch.setitem(globals(), 'Fresh', cls)       # pickled by name
    before = blocks.identity.Walk().cls(cls, 'the class')
    pickle.dumps(cls(2.0))
    assert '__slotnames__' in vars(cls)
    assert blocks.identity.Walk().cls(cls, 'the class') == before


def _resumes_after_a_sweep_on(executor, path):
    """The same sweep, before and after one on `executor`: the same keys,
    and the second call computes nothing."""
    sweep(LOOPS, VARIANTS, T, V, store=path, measure=counted,
          progress=False)
    keys, computed = _keys(path), len(CALLS)
    sweep(LOOPS, VARIANTS, T, V, executor=executor, progress=False,
          batch_size=1)
    CALLS.clear()
    records = sweep(LOOPS, VARIANTS, T, V, store=path, measure=counted,
                    progress=False)
    assert computed == len(LOOPS) * len(VARIANTS)
    assert CALLS == [] and _keys(path) == keys
    assert load_records(path) == records and len(records) == computed


def test_keys_stay_after_a_process_pool_sweep(tmp_path, pristine):
    with ProcessPoolExecutor(max_workers=2) as executor:
        _resumes_after_a_sweep_on(executor, tmp_path / 'study.db')


def test_keys_stay_after_a_thread_pool_sweep(tmp_path, pristine):
    with ThreadPoolExecutor(max_workers=2) as executor:
        _resumes_after_a_sweep_on(executor, tmp_path / 'study.db')


@pytest.mark.xdist_group('dask')
def test_keys_stay_after_a_dask_sweep_and_errors_are_themselves(
        tmp_path, pristine):
    distributed = pytest.importorskip('distributed')
    with distributed.LocalCluster(n_workers=1, processes=True,
                                  threads_per_worker=1,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        _resumes_after_a_sweep_on(client, tmp_path / 'study.db')
        _raises_itself_from(client)


@pytest.mark.slow
@pytest.mark.xdist_group('ray')
def test_keys_stay_after_a_ray_sweep_and_errors_are_themselves(
        tmp_path, pristine):
    ray = pytest.importorskip('ray')
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        executor = systems.RayExecutor()
        _resumes_after_a_sweep_on(executor, tmp_path / 'study.db')
        _raises_itself_from(executor)
    finally:
        if started:
            ray.shutdown()


#: Computes the keys of the module's sweep in a fresh process, sweeps on a
#: process pool there, and computes them again.
FRESH = """
import json, sys
from concurrent.futures import ProcessPoolExecutor
import systems
import tests.test_keys_and_hints as t
from systems.sweeps.fingerprint import loop_fingerprint

def keys(path):
    t.sweep(t.LOOPS, t.VARIANTS, t.T, t.V, store=path, measure=t.counted,
            progress=False)
    return t._keys(path)

if __name__ == '__main__':
    folder = sys.argv[1]
    before = keys(folder + '/before.db')
    loops = [loop_fingerprint(loop) for loop in t.LOOPS.values()]
    with ProcessPoolExecutor(max_workers=2) as executor:
        t.sweep(t.LOOPS, t.VARIANTS, t.T, t.V, executor=executor,
                progress=False, batch_size=1)
    t.CALLS.clear()
    after = keys(folder + '/before.db')
    print(json.dumps({'before': before, 'after': after, 'loops': loops,
                      'again': [loop_fingerprint(loop)
                                for loop in t.LOOPS.values()],
                      'computed': len(t.CALLS)}))
"""


def test_keys_are_the_same_in_fresh_processes_before_and_after_a_pool(
        tmp_path):
    script = tmp_path / 'fresh.py'
    script.write_text(FRESH)
    runs = []
    for seed in ('1', '2'):
        folder = tmp_path / seed
        folder.mkdir()
        child = subprocess.run(
            [sys.executable, str(script), str(folder)], cwd=ROOT,
            capture_output=True, text=True, timeout=300,
            env={**os.environ, 'PYTHONPATH': str(ROOT),
                 'PYTHONHASHSEED': seed})
        assert child.returncode == 0, child.stderr
        runs.append(json.loads(child.stdout.splitlines()[-1]))
    for run in runs:
        assert run['after'] == run['before'] and run['computed'] == 0
        assert run['again'] == run['loops']
    assert runs[0]['before'] == runs[1]['before']
    # And here (the loops' part: a record's key also holds the toolbox's
    # source as this process read it first).
    assert [loop_fingerprint(loop) for loop in LOOPS.values()] == \
        runs[0]['loops']


def _killing(resp):
    """Kills its pool worker (never the sweeping process) at kp = 30; the
    final angle."""
    if multiprocessing.parent_process() is not None and \
            resp.params.get('kp') == 30.0:
        os.kill(os.getpid(), signal.SIGKILL)
    return counted(resp)


def test_a_resume_after_a_killed_worker_computes_only_what_is_missing(
        tmp_path, pristine):
    """The issue's 40-run study: 44 records after a kill and a resume."""
    path = tmp_path / 'study.db'
    study = [{'kp': 20.0 + 0.5 * k} for k in range(40)]
    with pytest.raises(IncompleteSweepError, match='BrokenProcessPool') as \
            info, ProcessPoolExecutor(max_workers=1) as executor:
        sweep({'pid': LOOPS['pid']}, study, T, V, executor=executor,
              store=path, measure=_killing, batch_size=1, progress=False)
    finished = info.value.finished
    assert 1 <= finished < 40
    CALLS.clear()
    records = sweep({'pid': LOOPS['pid']}, study, T, V, store=path,
                    measure=_killing, progress=False)
    print(f"killed after {finished} runs; the resume computed {len(CALLS)}")
    assert len(CALLS) == 40 - finished            # only what was missing
    stored = load_records(path)
    assert stored == records and len(stored) == 40
    assert len({(r['study'], r['loop'], r['index']) for r in stored}) == 40
    assert (_rows(path, 'studies'), _rows(path, 'members'),
            _rows(path, 'records')) == (1, 40, 40)


def test_a_store_holds_one_member_per_run_of_a_study(tmp_path):
    path = tmp_path / 'study.db'
    sweep(LOOPS, VARIANTS[:1], T, V, store=path, progress=False)
    with sqlite3.connect(path) as db:
        row = db.execute('SELECT * FROM members').fetchone()
        with pytest.raises(sqlite3.IntegrityError, match='UNIQUE'):
            db.execute('INSERT INTO members VALUES (?, ?, ?, ?, ?, ?, ?, ?)',
                       (row[0], 99, *row[2:]))


def test_an_older_store_gets_the_unique_index_when_swept(tmp_path):
    path = tmp_path / 'study.db'
    sweep(LOOPS, VARIANTS[:1], T, V, store=path, measure=counted,
          progress=False)
    CALLS.clear()
    with sqlite3.connect(path) as db:
        db.execute('DROP INDEX member_runs')
    records = sweep(LOOPS, VARIANTS[:1], T, V, store=path, measure=counted,
                    progress=False)
    with sqlite3.connect(path) as db:
        assert db.execute("SELECT COUNT(*) FROM sqlite_master WHERE name = "
                          "'member_runs'").fetchone()[0] == 1
    assert CALLS == [] and load_records(path) == records


# -- errors that are themselves ----------------------------------------------

class GaveUpError(ArithmeticError):
    """An error whose constructor is not its message's: the standard
    pickle cannot rebuild it."""

    def __init__(self, block, at):
        super().__init__(f"block '{block}' gave up at t = {at:g} s")
        self.block, self.at = block, at


def _fragile_output(t, x, u, params):
    if params['fragile'] > 0 and t > 0.5:
        raise GaveUpError('fragile', 0.5)
    return [5.0 * (u[0] - u[1])]


FRAGILE = systems.closed_loop(ct.nlsys(
    None, _fragile_output, inputs=['yr', 'theta'], outputs=['i_ref'],
    params={'fragile': 0.0}, name='fragile'))


def _raises_itself_from(executor):
    """A block's error raised in a worker reaches the caller as itself."""
    with pytest.raises(GaveUpError) as info:
        sweep({'fragile': FRAGILE}, [{}, {'kp': 30.0}, {'fragile': 1.0}],
              T, V, executor=executor, batch_size=1, progress=False,
              path='python-control')
    error, stopped = info.value, info.value.stopped_sweep
    assert type(error) is GaveUpError and (error.block, error.at) == (
        'fragile', 0.5)
    assert str(error) == "block 'fragile' gave up at t = 0.5 s"
    assert (stopped.loop, stopped.index, stopped.total) == ('fragile', 2, 3)
    assert any("loop 'fragile', variant 2" in note
               for note in error.__notes__)
    return error


def test_an_error_in_a_pool_worker_reaches_the_caller_as_itself():
    with ProcessPoolExecutor(max_workers=2) as executor:
        error = _raises_itself_from(executor)
    assert '_fragile_output' in error.stopped_sweep.remote_traceback
    assert any('in the executor' in note and '_fragile_output' in note
               for note in error.__notes__)


def test_an_error_in_a_thread_reaches_the_caller_as_itself():
    with ThreadPoolExecutor(max_workers=2) as executor:
        _raises_itself_from(executor)


def test_threads_run_python_controls_route_each_with_its_own_parameters():
    """python-control keeps a run's parameters on the system: each worker
    thread simulates its own copy of the loop."""
    study, pid = [{'kp': 20.0 + 2 * k} for k in range(6)], {
        'pid': LOOPS['pid']}
    serial = sweep(pid, study, T, V, path='python-control', batch_size=1,
                   progress=False)
    with ThreadPoolExecutor(max_workers=3) as executor:
        threaded = sweep(pid, study, T, V, path='python-control',
                         batch_size=1, executor=executor, progress=False)
    assert threaded == serial


def test_an_error_here_reaches_the_caller_as_itself():
    _raises_itself_from(None)


def test_errors_travel_back_from_workers_with_type_message_and_attributes():
    held = GaveUpError('arm', 1.5)
    held.lock = threading.Lock()                 # cannot be pickled
    clash = blocks.ParameterClashError('kp', 'mine', 'current_pi', 'and x',
                                       ['current_pi'])
    for error in (GaveUpError('fragile', 0.5), held, clash,
                  ScalarKernelError('p', 'p_output', ['math.sin']),
                  UnknownNameError('gain', ['Kpp'], ['Kp', 'kp'])):
        back = pickle.loads(pickle.dumps(portable(error)))
        assert type(back) is type(error) and str(back) == str(error)
        assert received(portable(error)) is error     # not pickled
    assert back.unknown == ['Kpp']
    assert pickle.loads(pickle.dumps(portable(held))).at == 1.5


@pytest.mark.parametrize('method, closest', [
    ('lsoda', 'LSODA'), ('cvode', 'CVODE'), ('rk45', 'RK45'),
    ('Odeint', 'odeint'), ('FOO', None)])
def test_an_unknown_solver_is_refused_before_the_run(method, closest):
    for call in (
            lambda: systems.simulate(LOOPS['pid'], T, V,
                                     solve_ivp_method=method),
            lambda: sweep(LOOPS, VARIANTS, T, V, measure=counted,
                          solve_ivp_method=method, progress=False)):
        with pytest.raises(ValueError, match='unknown solve_ivp_method') \
                as info:
            call()
        message = str(info.value)
        assert type(info.value) is ValueError and repr(method) in message
        for name in registry.method_names():
            assert repr(name) in message
        if closest is not None:
            assert f"did you mean {closest!r}" in message
        else:
            assert 'did you mean' not in message
    assert CALLS == []


def test_the_solve_ivp_methods_are_scipys():
    assert set(registry.SOLVE_IVP_METHODS) == set(scipy_ivp.METHODS)
    assert registry.method_names()[:2] == ('CVODE', 'odeint')


def sine_output(t, yr, theta, K):
    return (K * math.sin(yr - theta),)


def _cosine(x):
    return cos(x)


def helper_output(t, yr, theta, K):
    return (K * _cosine(yr - theta) - K,)


def _closure_output():
    m = math

    def output(t, yr, theta, K):
        return (K * m.tanh(yr - theta),)

    return output


def numpy_output(t, yr, theta, K):
    return (K * np.sin(yr - theta) * math.pi / math.pi,)


@pytest.mark.parametrize('output, call', [
    (sine_output, 'math.sin'), (helper_output, 'math.cos'),
    (_closure_output(), 'math.tanh')])
def test_a_kernel_calling_math_is_refused_by_the_numpy_path(output, call):
    loop = systems.closed_loop(controller(output))
    with pytest.raises(ScalarKernelError) as info:
        numpy_loop(loop)                         # when the path is built
    error = info.value
    assert (error.block, error.function, error.calls) == (
        'p_controller', output.__qualname__, (call,))
    message = str(error)
    assert "block 'p_controller'" in message and call in message
    assert f"np.{call.partition('.')[2]}" in message
    assert "path='compiled'" in message
    for arguments in ({'path': 'numpy'}, {'solve_ivp_method': 'RK45'}):
        with pytest.raises(ScalarKernelError, match=call):
            systems.simulate(loop, T, V, **arguments)
        with pytest.raises(ScalarKernelError, match=call):
            sweep({'mine': loop}, VARIANTS, T, V, measure=counted,
                  progress=False, **arguments)
    assert CALLS == []                           # before any run
    resp = systems.simulate(loop, T, V, path='python-control')
    assert np.all(np.isfinite(resp.outputs['theta']))


@needs_numba
def test_the_compiled_path_runs_a_kernel_calling_math():
    loop = systems.closed_loop(controller(sine_output))
    resp = systems.simulate(loop, T, V)
    python = systems.simulate(loop, T, V, path='python-control')
    assert resp.outputs['theta'][-1] == pytest.approx(
        python.outputs['theta'][-1], abs=1e-5)


def test_a_kernel_with_numpy_functions_and_math_constants_runs_on_numpy():
    loop = systems.closed_loop(controller(numpy_output))
    numpy_loop(loop)
    systems.simulate(loop, T, V, path='numpy')


# -- hints that point the way ------------------------------------------------

def _users_kp_loop():
    def output(t, yr, theta, Kp):
        return (Kp * (yr - theta),)

    with warnings.catch_warnings():
        warnings.simplefilter('ignore', blocks.ParameterCaseWarning)
        return systems.closed_loop(controller(output, params={'Kp': 8.0}))


def test_an_unknown_parameter_suggests_the_users_own_first():
    loop = _users_kp_loop()
    for call in (lambda: systems.simulate(loop, T, V, params={'Kpp': 20}),
                 lambda: sweep({'mine': loop}, [{'Kpp': 20}], T, V,
                               measure=counted, progress=False)):
        with pytest.raises(UnknownNameError,
                           match="'Kpp': did you mean 'Kp' or 'kp'"), \
                warnings.catch_warnings():
            warnings.simplefilter('ignore', blocks.ParameterCaseWarning)
            call()
    assert CALLS == []
    assert systems.errors.closest_names('kpp', ['Kp', 'kp']) == ['kp', 'Kp']


def test_a_clash_says_to_prefix_your_own_block():
    mine = controller(params={'kp': 8.0}, output=lambda t, yr, theta, kp: (
        kp * (yr - theta),))
    with pytest.raises(blocks.ParameterClashError) as info:
        systems.closed_loop(mine)
    message = str(info.value)
    assert "your own block 'p_controller'" in message
    assert "blocks.prefixed(your_block, 'my_')" in message
    assert "'current_pi_'" not in message
    loop = systems.closed_loop(blocks.prefixed(mine, 'my_'))   # the way out
    assert {'my_kp', 'kp'} <= blocks.parameter_names(loop)
    with pytest.raises(blocks.ParameterClashError,
                       match="your own block of the two: blocks.prefixed"):
        blocks.check_parameter_clashes(
            [mine, blocks.pi_current_controller(25.0, 0.005)])


def test_a_case_warning_says_to_prefix_your_own_block():
    def output(t, yr, theta, Kp):
        return (Kp * (yr - theta),)

    with pytest.warns(blocks.ParameterCaseWarning,
                      match="your own block 'p_controller'"):
        systems.closed_loop(controller(output, params={'Kp': 8.0}))


C = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])


@pytest.mark.parametrize('unnamed', [C, ct.tf([10.0], [0.01, 1.0])],
                         ids=['ss', 'tf'])
def test_an_unnamed_linear_controller_is_told_how_to_name_its_output(
        unnamed):
    with pytest.raises(systems.SignalError) as info:
        systems.closed_loop([ct.summing_junction(inputs=['yr', '-theta'],
                                                 output='e'), unnamed])
    message = str(info.value)
    assert "must output 'i_ref'" in message and "'y[0]'" in message
    assert "ct.ss(C, inputs='e', outputs='i_ref')" in message
    assert "ct.tf(num, den, inputs='e', outputs='i_ref')" in message
    with pytest.raises(systems.SignalError, match=r"reads 'u\[0\]'.*ct\.ss"):
        systems.closed_loop([ct.summing_junction(
            inputs=['yr', '-theta'], output='e'), ct.ss(
                C, outputs='i_ref')])
    named = (ct.ss(C, inputs='e', outputs='i_ref') if isinstance(
        unnamed, ct.StateSpace) else ct.tf(unnamed, inputs='e',
                                           outputs='i_ref'))
    systems.closed_loop([ct.summing_junction(inputs=['yr', '-theta'],
                                             output='e'), named])


@pytest.mark.parametrize('second', [
    'distinct', 'same', 'other output'])
def test_two_blocks_of_one_name_are_named_once(second):
    first = controller()
    other = {'distinct': controller(), 'same': first,
             'other output': blocks.Block(
                 blocks.Kernel(params=('K3',), output=lambda t, yr, theta,
                               K3: (K3 * yr,)), inputs=['yr', 'theta'],
                 outputs=['i_ff'], params={'K3': 1.0},
                 name='p_controller')}[second]
    with pytest.raises(blocks.BlockNameError) as info:
        systems.closed_loop([first, other])
    message = str(info.value)
    assert message.count("'p_controller'") == 1
    assert ('give it once' in message) == (second == 'same')
    if second != 'same':
        assert "block.copy(name='p_controller_2')" in message
        renamed = other.copy(name='p_controller_2')
        if second == 'other output':
            systems.closed_loop([first, renamed], outputs=['i_ff'])


def test_a_block_named_like_the_toolboxs_is_named_once():
    with pytest.raises(blocks.BlockNameError, match="2 blocks are named "
                       "'current_pi'"):
        systems.closed_loop(controller(name='current_pi'))


def test_a_change_time_inside_the_interval_runs():
    loop = systems.pid_loop()
    resp = systems.simulate_with_change(loop, T, V, change_time=1e-10,
                                        params_after={'kp': 30.0})
    assert len(resp.time) == len(T) + 1 and resp.time[1] == 1e-10
    assert np.all(np.isfinite(resp.outputs['theta']))
    end = systems.simulate_with_change(loop, T, V, T[-1] - 1e-10,
                                       params_after={'kp': 30.0})
    assert end.time[-2] == T[-1] - 1e-10


@pytest.mark.parametrize('change_time, match', [
    (0.0, r"change_time \(0\) must lie in the open interval \(0, 1\)"),
    (1.0, r"change_time \(1\) must lie in the open interval \(0, 1\)"),
    (1e-300, r"change_time \(1e-300\) lies in the open interval \(0, 1\) "
             r"of timepts but too near its start.*1e-300 s"),
    (np.nan, "change_time")])
def test_a_change_time_that_cannot_run_is_named_with_its_interval(
        change_time, match):
    with pytest.raises(ValueError, match=match) as info:
        systems.simulate_with_change(systems.pid_loop(), T, V, change_time,
                                     params_after={'kp': 30.0})
    assert 'timepts must be' not in str(info.value)
