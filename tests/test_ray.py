"""Sweeps on a real Ray cluster through `systems.RayExecutor`.

One local Ray instance of two CPUs serves the module (``ray.init`` takes
seconds).  A sweep on it gives the serial records; a worker killed
mid-sweep loses nothing: Ray reruns its task, or, without retries, the
sweep stops with `IncompleteSweepError`, every finished run stored, and
calling it again finishes the rest.  Without ray the tests skip, saying
how to install it; under ``CI=true`` a missing ray is a failure.
"""

import math
import os
import signal
import sqlite3
from pathlib import Path

import pytest

import systems
from systems import IncompleteSweepError, load_records, sweep

try:
    import ray
except ImportError:               # the 'ray' extra is not installed
    ray = None

# One worker of pytest-xdist runs them all, on one Ray of its own.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group('ray')]

TIMEPTS, V = systems.setpoint_steps([0.5], hold=1.0)
LOOPS = {'pid': systems.pid_loop(),
         'adaptive': systems.adaptive_loop(monitor=False)}
VARIANTS = [{'kp': 20.0 + 2 * k} for k in range(6)]

#: The folder of the kill markers (its path from the environment, which
#: Ray's workers inherit from the process that starts Ray).
MARKS = 'INTERLACED_TEST_RAY_MARKS'


@pytest.fixture(scope='module', autouse=True)
def cluster(tmp_path_factory):
    """One local Ray instance of two CPUs for the module's tests."""
    if ray is None:
        reason = ("ray is not installed, so the Ray adapter is not tested: "
                  "pip install -e '.[ray]'")
        if os.environ.get('CI') == 'true':
            pytest.fail(reason)
        pytest.skip(reason)
    os.environ[MARKS] = str(tmp_path_factory.mktemp('ray'))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield
    finally:
        ray.shutdown()
        del os.environ[MARKS]


def _close(a, b, rtol=1e-8):
    return a.keys() == b.keys() and all(
        a[k] == b[k] or math.isclose(a[k], b[k], rel_tol=rtol)
        for k in a)


def _same_metrics(records, serial):
    return all(_close(a['metrics'], b['metrics'])
               for a, b in zip(records, serial, strict=True))


def _mark(name):
    return Path(os.environ[MARKS]) / name


def _killed_once(resp, name):
    """Kill this process the first time it measures kp = 26 (the marker
    `name` remembers it), then measure as `systems.metrics`."""
    if resp.params.get('kp') == 26.0 and not _mark(name).exists():
        _mark(name).touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return systems.metrics(resp)


def dies_once_retried(resp):
    """`systems.metrics`, after killing its worker once (retried)."""
    return _killed_once(resp, 'retried')


def dies_once_unretried(resp):
    """`systems.metrics`, after killing its worker once (not retried)."""
    return _killed_once(resp, 'unretried')


def _stored(path):
    with sqlite3.connect(path) as db:
        return db.execute('SELECT COUNT(*) FROM records').fetchone()[0]


def test_the_executor_counts_the_two_cpus():
    assert systems.RayExecutor().workers == 2


def test_a_sweep_on_ray_gives_the_serial_records():
    serial = sweep(LOOPS, VARIANTS, TIMEPTS, V, progress=False,
                   batch_size=2)
    on_ray = sweep(LOOPS, VARIANTS, TIMEPTS, V, progress=False,
                   executor=systems.RayExecutor(), batch_size=2)
    assert [(r['loop'], r['index']) for r in on_ray] == \
        [(r['loop'], r['index']) for r in serial]
    assert _same_metrics(on_ray, serial)


def test_a_killed_worker_is_retried_and_nothing_is_lost(tmp_path):
    path = tmp_path / 'study.db'
    records = sweep({'pid': LOOPS['pid']}, VARIANTS, TIMEPTS, V,
                    progress=False, executor=systems.RayExecutor(),
                    store=path, measure=dies_once_retried, batch_size=1)
    assert _mark('retried').exists()          # a worker was killed
    assert [r['index'] for r in records] == list(range(len(VARIANTS)))
    assert all(r['ok'] for r in records)
    assert _stored(path) == len(VARIANTS)     # each run stored once
    serial = sweep({'pid': LOOPS['pid']}, VARIANTS, TIMEPTS, V,
                   progress=False, batch_size=1)
    assert _same_metrics(load_records(path), serial)


def test_without_retries_a_killed_worker_stops_the_sweep_and_a_resume_finishes(
        tmp_path):
    path = tmp_path / 'study.db'
    arguments = ({'pid': LOOPS['pid']}, VARIANTS, TIMEPTS, V)
    with pytest.raises(IncompleteSweepError) as stopped:
        sweep(*arguments, progress=False, store=path,
              executor=systems.RayExecutor(max_retries=0),
              measure=dies_once_unretried, batch_size=1)
    assert _mark('unretried').exists()
    error = stopped.value
    assert error.finished < error.total == len(VARIANTS)
    assert isinstance(error.__cause__, ray.exceptions.RayError)
    # Every finished run is in the store, and only those.
    assert _stored(path) == error.finished
    assert sorted(r['index'] for r in load_records(path)) == \
        sorted(r['index'] for r in error.records)
    resumed = sweep(*arguments, progress=False, store=path,
                    executor=systems.RayExecutor(max_retries=0),
                    measure=dies_once_unretried, batch_size=1)
    assert [r['index'] for r in resumed] == list(range(len(VARIANTS)))
    assert _stored(path) == len(VARIANTS)
    serial = sweep({'pid': LOOPS['pid']}, VARIANTS, TIMEPTS, V,
                   progress=False, batch_size=1)
    assert _same_metrics(resumed, serial)


def test_an_executor_whose_ray_is_shut_down_is_refused(monkeypatch):
    executor = systems.RayExecutor()
    monkeypatch.setattr(ray, 'is_initialized', lambda: False)
    with pytest.raises(ValueError, match='Ray is shut down'):
        sweep(LOOPS, VARIANTS, TIMEPTS, V, progress=False, executor=executor)
