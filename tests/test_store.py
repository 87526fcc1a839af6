"""The sweep's store: keys that cover what determines a record, resumes,
killed and concurrent writers, damaged files, several studies."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import control as ct
import numpy as np
import pytest

import blocks
import systems
from systems import (
    FingerprintError,
    IncompleteSweepError,
    StoreError,
    UnknownNameError,
    load_records,
    sweep,
)
from systems.simulation.routes import choose
from systems.sweeps.fingerprint import loop_fingerprint

ROOT = Path(__file__).parents[1]
TIMEPTS, V = systems.setpoint_steps([0.5], hold=1.0)
PID = {'pid': systems.pid_loop()}
KP = [{'kp': kp} for kp in (20.0, 22.0, 24.0, 26.0, 28.0, 30.0)]

#: Runs measured in this process (mutable: not part of a record's key).
CALLS = []
PEEK = []

#: Environment variables of `logged`, read at each call.
LOG, KILL_AT = 'INTERLACED_TEST_LOG', 'INTERLACED_TEST_KILL_AT'


def final_theta(resp):
    CALLS.append(1)
    return {'final_theta': float(resp.outputs['theta'][-1])}


def largest_theta(resp):
    CALLS.append(1)
    return {'final_theta': float(np.max(resp.outputs['theta']))}


@pytest.fixture(autouse=True)
def _no_calls_yet():
    CALLS.clear()


def logged(resp):
    """A measure that logs each call to the file `LOG` names, in any
    process, and kills its process at the `KILL_AT`-th call."""
    calls = 0
    if os.environ.get(LOG):
        with open(os.environ[LOG], 'a') as file:
            file.write(f'{os.getpid()}\n')
        calls = len(Path(os.environ[LOG]).read_text().splitlines())
    if os.environ.get(KILL_AT) and calls == int(os.environ[KILL_AT]):
        os.kill(os.getpid(), signal.SIGKILL)
    return {'final_theta': float(resp.outputs['theta'][-1])}


def child_sweep(path, count, batch_size=None, ready=None, go=None):
    """A sweep in a process of its own (see `_start`)."""
    if ready:
        Path(ready).touch()
        while not Path(go).exists():
            time.sleep(0.01)
    sweep(PID, _kp(count), TIMEPTS, V, progress=False, measure=logged,
          store=path, batch_size=batch_size)


def _kp(count):
    return [{'kp': 20.0 + k} for k in range(count)]


def _start(*arguments, **environment):
    code = f"import tests.test_store as t; t.child_sweep(*{arguments!r})"
    return subprocess.Popen(
        [sys.executable, '-c', code], cwd=ROOT,
        env={**os.environ, 'PYTHONPATH': str(ROOT), **environment})


def _rows(path, table):
    with sqlite3.connect(path) as db:
        return db.execute(f'SELECT COUNT(*) FROM {table}').fetchone()[0]


def _lines(path):
    return len(Path(path).read_text().splitlines()) if Path(path).exists() \
        else 0


def test_records_read_back_as_the_sweep_returned_them(tmp_path):
    path = tmp_path / 'study.db'
    variants = [systems.physical_variant(payload=2), {'kp': 30.0}]
    records = sweep(PID, variants, TIMEPTS, V, progress=False, store=path,
                    study='heavy')
    back = load_records(path)
    assert [r['study'] for r in back] == ['heavy', 'heavy']
    assert [{**r, 'params': None} for r in back] == \
        [{**r, 'params': None} for r in records]
    assert back[0]['factors'] == {'payload': 2}
    assert back[0]['params'] == pytest.approx(dict(variants[0]))
    again = sweep(PID, variants, TIMEPTS, V, progress=False, store=path,
                  study='heavy', measure=systems.metrics)
    assert again == records


def test_a_dataframe_has_each_factor_as_a_column(tmp_path, monkeypatch):
    import pandas
    path = tmp_path / 'study.db'
    sweep(PID, systems.physical_grid(payload=[0, 2], friction=[1, 3]),
          TIMEPTS, V, progress=False, store=path)
    frame = systems.to_dataframe(load_records(path))
    assert isinstance(frame, pandas.DataFrame) and len(frame) == 4
    assert list(frame['payload']) == [0, 0, 2, 2]
    assert list(frame['friction']) == [1, 3, 1, 3]
    assert 'params.a1' in frame and 'iae' in frame
    monkeypatch.setitem(sys.modules, 'pandas', None)     # not installed
    with pytest.raises(ImportError, match='pandas'):
        systems.to_dataframe(load_records(path))


def test_an_identical_call_resumes_and_reordered_variants_are_reused(
        tmp_path):
    path = tmp_path / 'study.db'
    first = sweep(PID, KP[:3], TIMEPTS, V, progress=False, store=path,
                  measure=final_theta)
    assert len(CALLS) == 3
    CALLS.clear()
    again = sweep(PID, KP[2::-1], TIMEPTS, V, progress=False, store=path,
                  measure=final_theta)
    assert CALLS == []
    assert [r['metrics'] for r in again] == [r['metrics']
                                            for r in first[::-1]]


def _sensor_loop(seed):
    return {'pid': systems.pid_loop(sensor=blocks.angle_sensor(
        noise_std=1e-3, seed=seed))}


# Each change to a call that makes its records differ: base and change.
CHANGES = {
    'time grid': ({}, {'timepts': systems.setpoint_steps([0.5], 1.2)[0],
                       'v': 0.5}),
    'set-point': ({}, {'v': 0.6}),
    'loop under the same name': ({}, {'loops': {'pid': systems.pid_loop(
        pid={'pid_kp': 12.0})}}),
    'sensor seed (construction)': ({'loops': _sensor_loop(1)},
                                   {'loops': _sensor_loop(2)}),
    'initial estimates': ({'loops': {'pid': systems.adaptive_loop(
        monitor=False)}}, {'loops': {'pid': systems.adaptive_loop(
            monitor=False)}, 'estimates': {'b0': 7.0}}),
    'tolerances': ({}, {'solve_ivp_kwargs': {'rtol': 1e-6}}),
    'solver': ({}, {'solve_ivp_method': 'BDF'}),
    'initial state': ({}, {'initial_state': {'arm_theta': 0.1}}),
    'state bounds': ({}, {'state_bounds': {'arm_omega': 500.0}}),
    'step budget': ({}, {'step_budget': 10**6}),
    'simulation path': ({}, {'path': 'python-control'}),
    'simulation path (numpy)': ({}, {'path': 'numpy'}),
    'measure': ({}, {'measure': largest_theta}),
}


def _same_route(change):
    """Whether the change asks for the route the base call takes anyway
    (path='numpy' where the compiled path is off): the same computation,
    so the same key (a key that changes when nothing changed loses
    work)."""
    base, changed = CHANGES[change]
    if set(changed) != {'path'}:
        return False
    loop = PID['pid']
    auto, asked = (choose(loop, warn=False),
                   choose(loop, path=changed['path'], warn=False))
    return (auto.path, auto.method) == (asked.path, asked.method)


@pytest.mark.parametrize('change', CHANGES)
def test_a_resume_with_anything_different_recomputes(tmp_path, change):
    base, changed = CHANGES[change]

    def call(arguments, store):
        arguments = {'loops': PID, 'timepts': TIMEPTS, 'v': V,
                     'measure': final_theta, **arguments}
        return sweep(arguments.pop('loops'), KP[:2],
                     arguments.pop('timepts'), arguments.pop('v'),
                     progress=False, store=store, **arguments)

    path = tmp_path / 'study.db'
    call(base, path)
    CALLS.clear()
    resumed = call(changed, path)
    # Both runs computed again, unless the change asks for what ran.
    assert len(CALLS) == (0 if _same_route(change) else 2)
    fresh = call(changed, None)
    assert [r['metrics'] for r in resumed] == [r['metrics'] for r in fresh]
    assert _rows(path, 'records') == (2 if _same_route(change) else 4)


def test_estimates_do_not_change_the_records_of_a_loop_without_a_law(
        tmp_path):
    path = tmp_path / 'study.db'
    sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
          measure=final_theta)
    CALLS.clear()
    sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
          measure=final_theta, estimates={'b0': 7.0})
    assert CALLS == []


def test_the_issues_stale_records_are_not_returned(tmp_path):
    """Issue 11: a resume with another set-point returned the records of
    the first (IAE 0.0242 against a fresh 0.0553)."""
    path = tmp_path / 'study.db'
    loops = {'adaptive': systems.adaptive_loop(monitor=False)}
    sweep(loops, KP[:3], TIMEPTS, V, progress=False, store=path)
    other = 2.5 * np.asarray(V)
    resumed = sweep(loops, KP[:3], TIMEPTS, other, progress=False,
                    store=path)
    fresh = sweep(loops, KP[:3], TIMEPTS, other, progress=False)
    assert [r['metrics']['iae'] for r in resumed] == \
        [r['metrics']['iae'] for r in fresh]


def test_a_plain_blocks_code_and_closure_are_in_the_key():
    def controller(gain):
        def output(t, x, u, params):
            return [gain * (u[0] - u[1])]
        return systems.closed_loop(ct.nlsys(
            None, output, inputs=['yr', 'theta'], outputs=['i_ref'],
            name='p'))

    assert loop_fingerprint(controller(5.0)) == \
        loop_fingerprint(controller(5.0))
    assert loop_fingerprint(controller(5.0)) != \
        loop_fingerprint(controller(6.0))


def test_a_block_that_cannot_be_keyed_is_refused_with_a_store(tmp_path):
    lock = threading.Lock()

    def output(t, x, u, params):
        with lock:
            return [5.0 * (u[0] - u[1])]

    loop = systems.closed_loop(ct.nlsys(
        None, output, inputs=['yr', 'theta'], outputs=['i_ref'],
        name='locked'))
    with pytest.raises(FingerprintError, match="block 'locked'.*'lock'"):
        sweep({'locked': loop}, [{}], TIMEPTS, V, progress=False,
              store=tmp_path / 'study.db', measure=final_theta)
    assert CALLS == []
    records = sweep({'locked': loop}, [{}], TIMEPTS, V, progress=False)
    assert records[0]['ok']


def test_mistakes_raise_before_anything_is_written(tmp_path):
    path = tmp_path / 'study.db'
    with pytest.raises(ValueError, match='v must'):
        sweep(PID, KP, TIMEPTS, np.zeros(3), progress=False, store=path)
    with pytest.raises(TypeError, match='solve_ivp_methd'):
        sweep(PID, KP, TIMEPTS, V, progress=False, store=path,
              solve_ivp_methd='BDF')
    assert not path.exists()


def test_a_study_redone_under_its_name_shows_only_the_fixed_call(tmp_path):
    path = tmp_path / 'study.db'
    bad = sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
                study='robust', solve_ivp_kwargs={'rtol': 1e-2,
                                                  'atol': 1e-2})
    fixed = sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
                  study='robust')
    back = load_records(path, study='robust')
    assert [r['metrics'] for r in back] == [r['metrics'] for r in fixed]
    assert [r['metrics'] for r in back] != [r['metrics'] for r in bad]


def test_studies_live_side_by_side_and_share_their_runs(tmp_path):
    path = tmp_path / 'study.db'
    loops = {'pid': PID['pid'],
             'adaptive': systems.adaptive_loop(monitor=False)}
    sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path, study='a',
          measure=final_theta)
    sweep(loops, KP[:3], TIMEPTS, V, progress=False, store=path,
          study='b', measure=final_theta)
    assert len(CALLS) == 2 + 1 + 3          # the shared runs once
    assert [r['index'] for r in load_records(path, study='a')] == [0, 1]
    assert len(load_records(path, study='b')) == 6
    assert len(load_records(path)) == 8
    assert {r['loop'] for r in load_records(path, study='b',
                                            loop='adaptive')} == {'adaptive'}
    with pytest.raises(UnknownNameError, match="'c'"):
        load_records(path, study='c')
    with pytest.raises(UnknownNameError, match="'PID'"):
        load_records(path, loop='PID')


def peeking(resp):
    """Reads the store (`PEEK`) while the sweep writes it."""
    CALLS.append(len(load_records(PEEK[0])))
    return {}


def test_readers_see_the_records_while_a_study_runs(tmp_path):
    PEEK[:] = [tmp_path / 'study.db']
    sweep(PID, KP[:3], TIMEPTS, V, progress=False, store=PEEK[0],
          measure=peeking, batch_size=1)
    assert CALLS == [0, 1, 2]


def test_a_process_killed_mid_sweep_loses_nothing_and_duplicates_nothing(
        tmp_path):
    path, log = tmp_path / 'study.db', tmp_path / 'calls.log'
    child = _start(str(path), 6, 1, **{LOG: str(log), KILL_AT: '4'})
    assert child.wait(timeout=120) == -signal.SIGKILL
    assert _rows(path, 'records') == 3        # finished before the kill
    # Resumed by another process, as after a crash: the keys are the same.
    assert _start(str(path), 6, 1, **{LOG: str(log)}).wait(timeout=120) == 0
    # The killed run (4th) ran twice; the three stored ones once.
    assert _lines(log) == 4 + 3
    assert [r['index'] for r in load_records(path)] == list(range(6))
    assert _rows(path, 'records') == 6 and _rows(path, 'claims') == 0


def test_two_processes_sweeping_one_study_compute_each_run_once(tmp_path):
    path, log = tmp_path / 'study.db', tmp_path / 'calls.log'
    go = tmp_path / 'go'
    ready = [tmp_path / f'ready{k}' for k in (0, 1)]
    children = [_start(str(path), 16, None, str(r), str(go),
                       **{LOG: str(log)}) for r in ready]
    deadline = time.monotonic() + 120
    while not all(r.exists() for r in ready):
        assert time.monotonic() < deadline
        time.sleep(0.01)
    go.touch()                                # both start sweeping now
    assert [child.wait(timeout=120) for child in children] == [0, 0]
    computed_twice = _lines(log) - 16
    print(f"two writers: {_lines(log)} computations of 16 runs")
    assert computed_twice == 0
    assert _rows(path, 'records') == 16
    assert [r['index'] for r in load_records(path)] == list(range(16))


def _claim_for(path, keys, host, beat):
    with sqlite3.connect(path) as db:
        db.executemany('INSERT INTO claims VALUES (?, ?, ?, ?, ?)',
                       [(k, 'another', host, 1, beat) for k in keys])


def _keys(path):
    with sqlite3.connect(path) as db:
        return [row[0] for row in db.execute('SELECT key FROM members')]


def test_a_run_claimed_by_a_silent_process_is_taken_over(tmp_path,
                                                        monkeypatch):
    path = tmp_path / 'study.db'
    sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
          measure=final_theta)
    key = _keys(path)[1]
    with sqlite3.connect(path) as db:
        db.execute('DELETE FROM records WHERE key = ?', (key,))
    _claim_for(path, [key], 'elsewhere', time.time())
    monkeypatch.setattr(systems.sweeps.store, 'STALE_AFTER', 1.0)
    CALLS.clear()
    records = sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
                    measure=final_theta)
    assert len(CALLS) == 1 and all(r['ok'] for r in records)


def test_a_run_another_process_finishes_is_not_computed_again(tmp_path):
    path = tmp_path / 'study.db'
    sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
          measure=final_theta)
    key = _keys(path)[1]
    with sqlite3.connect(path) as db:
        row = db.execute('SELECT * FROM records WHERE key = ?',
                         (key,)).fetchone()
        db.execute('DELETE FROM records WHERE key = ?', (key,))
    _claim_for(path, [key], 'elsewhere', time.time())

    def finish():
        time.sleep(1.0)
        with sqlite3.connect(path) as db:
            db.execute(f"INSERT INTO records VALUES ({', '.join('?' * 10)})",
                       row)
            db.execute('DELETE FROM claims')

    other = threading.Thread(target=finish)
    other.start()
    CALLS.clear()
    records = sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
                    measure=final_theta)
    other.join()
    assert CALLS == [] and all(r['ok'] for r in records)


def killed_in_a_transaction(path):
    """Deletes every record and writes half a one, then dies uncommitted."""
    db = sqlite3.connect(path, isolation_level=None)
    db.execute('PRAGMA journal_mode=WAL')
    db.execute('BEGIN IMMEDIATE')
    db.execute('DELETE FROM records')
    db.execute("INSERT INTO records VALUES ('half', 1, NULL, '{\"final_',"
               " 'numpy', 0, 'host', 1, 0, NULL)")
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_process_killed_mid_transaction_leaves_the_store_whole(tmp_path):
    path = tmp_path / 'study.db'
    before = sweep(PID, KP[:3], TIMEPTS, V, progress=False, store=path,
                   measure=final_theta)
    code = ("import tests.test_store as t; "
            f"t.killed_in_a_transaction({str(path)!r})")
    child = subprocess.run([sys.executable, '-c', code], cwd=ROOT,
                           env={**os.environ, 'PYTHONPATH': str(ROOT)},
                           timeout=120)
    assert child.returncode == -signal.SIGKILL
    CALLS.clear()
    after = sweep(PID, KP[:3], TIMEPTS, V, progress=False, store=path,
                  measure=final_theta)
    assert CALLS == [] and after == before
    assert _rows(path, 'records') == 3


def test_a_full_disk_stops_the_sweep_without_half_a_record(tmp_path,
                                                          monkeypatch):
    def bulky(resp):
        CALLS.append(1)
        return {'theta': np.asarray(resp.outputs['theta']).tolist() * 20}

    path = tmp_path / 'study.db'
    sweep(PID, KP[:1], TIMEPTS, V, progress=False, store=path,
          measure=bulky)
    connect = systems.sweeps.store._connect

    def small_disk(file, readonly=False):
        db = connect(file, readonly)
        pages = db.execute('PRAGMA page_count').fetchone()[0]
        db.execute(f'PRAGMA max_page_count = {pages + 60}')
        return db

    monkeypatch.setattr(systems.sweeps.store, '_connect', small_disk)
    with pytest.raises(IncompleteSweepError, match='full') as info:
        sweep(PID, KP, TIMEPTS, V, progress=False, store=path,
              measure=bulky, batch_size=1)
    monkeypatch.undo()
    kept = load_records(path, study=info.value.records[0]['study']) \
        if info.value.records else []           # whole records only
    assert 1 <= info.value.finished == len(kept) < len(KP)
    CALLS.clear()
    sweep(PID, KP, TIMEPTS, V, progress=False, store=path, measure=bulky)
    assert len(CALLS) == len(KP) - len(kept)


def test_a_corrupt_record_is_reported_and_computed_again(tmp_path):
    path = tmp_path / 'study.db'
    sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
          measure=final_theta)
    with sqlite3.connect(path) as db:
        db.execute("UPDATE records SET metrics = '{not json' WHERE key = ?",
                   (_keys(path)[1],))
    with pytest.raises(StoreError, match="loop 'pid', variant 1"):
        load_records(path)
    CALLS.clear()
    with pytest.warns(UserWarning, match='corrupt'):
        sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
              measure=final_theta)
    assert len(CALLS) == 1 and len(load_records(path)) == 2


def test_files_that_are_no_store_are_refused_before_any_run(tmp_path):
    jsonl = tmp_path / 'records.jsonl'
    jsonl.write_text(json.dumps({'loop': 'pid', 'index': 0}) + '\n{}\n42\n')
    garbage = tmp_path / 'garbage.db'
    # Seeded: the same bytes in every run (no JSON line, no SQLite header).
    garbage.write_bytes(b'{\x00' + np.random.default_rng(0).bytes(4094))
    other = tmp_path / 'other.db'
    with sqlite3.connect(other) as db:
        db.execute('CREATE TABLE t (x)')
    truncated = tmp_path / 'truncated.db'
    sweep(PID, [{'kp': kp} for kp in range(20, 60)], TIMEPTS, V,
          progress=False, store=truncated, measure=final_theta)
    data = truncated.read_bytes()
    truncated.write_bytes(data[:len(data) // 2])
    CALLS.clear()
    for path, match in [(jsonl, 'JSON-lines'), (garbage, 'not a sweep '
                        'store'), (other, 'something else'),
                        (truncated, 'damaged'), (tmp_path, 'cannot be '),
                        (tmp_path / 'no' / 'such.db', 'cannot be ')]:
        with pytest.raises(StoreError, match=match):
            sweep(PID, KP[:1], TIMEPTS, V, progress=False, store=path,
                  measure=final_theta)
        if path.is_file():
            with pytest.raises(StoreError, match=match):
                load_records(path)
    assert CALLS == []
    with pytest.raises(FileNotFoundError):
        load_records(tmp_path / 'missing.db')


def test_an_empty_file_becomes_a_store(tmp_path):
    path = tmp_path / 'study.db'
    path.touch()
    assert sweep(PID, KP[:1], TIMEPTS, V, progress=False, store=path)[0][
        'ok']
    assert len(load_records(path)) == 1


def test_processes_creating_one_store_at_once_wait_for_each_other(tmp_path):
    """A new file turned to WAL by several connections at the same instant:
    SQLite answers "database is locked" at once to all but one (its
    deadlock rule, without the busy handler), which made one of two
    sweepers fail in CI; `store._wal` waits its turn.  (Measured: three
    connections in 100 trials, 8 failures with the plain pragma.)"""
    from systems.sweeps.store import _wal

    def trial(path):
        barrier, errors = threading.Barrier(3), []

        def connect():
            connection = sqlite3.connect(path, timeout=60,
                                         isolation_level=None)
            barrier.wait()
            try:
                _wal(connection)
                connection.execute('BEGIN IMMEDIATE')
                connection.execute('CREATE TABLE IF NOT EXISTS t (x)')
                connection.execute('COMMIT')
            except sqlite3.OperationalError as error:
                errors.append(error)
            finally:
                connection.close()

        threads = [threading.Thread(target=connect) for _ in range(3)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        return errors

    for k in range(100):
        assert trial(tmp_path / f'new{k}.db') == []
