"""Sweeps on a real distributed engine: a Dask cluster of two worker
processes, a worker killed mid-sweep (Ray: tests/test_ray.py)."""

import math
import os
import signal
import sqlite3
from pathlib import Path

import distributed
import pytest

import systems
from systems import load_records, sweep

# One worker of pytest-xdist runs them (clusters of their own, one port).
pytestmark = pytest.mark.xdist_group('dask')

TIMEPTS, V = systems.setpoint_steps([0.5], hold=1.0)
LOOPS = {'pid': systems.pid_loop(),
         'adaptive': systems.adaptive_loop(monitor=False)}
VARIANTS = [{'kp': 20.0 + 2 * k} for k in range(6)]

#: Marker file of `dies_once` (its path from the environment).
MARK = 'INTERLACED_TEST_KILL_MARK'


@pytest.fixture(scope='module')
def client(tmp_path_factory):
    # Set before the cluster starts: a worker restarted after a kill
    # inherits it too.
    os.environ[MARK] = str(tmp_path_factory.mktemp('dask') / 'killed')
    with distributed.LocalCluster(n_workers=2, processes=True,
                                  threads_per_worker=1,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        yield client


def _close(a, b, rtol=1e-8):
    return a.keys() == b.keys() and all(
        a[k] == b[k] or math.isclose(a[k], b[k], rel_tol=rtol)
        for k in a)


def test_a_client_passed_as_it_is_gives_the_serial_records(client):
    # The same tasks (batch_size) on the cluster and here.
    serial = sweep(LOOPS, VARIANTS, TIMEPTS, V, progress=False,
                   batch_size=2)
    on_dask = sweep(LOOPS, VARIANTS, TIMEPTS, V, progress=False,
                    executor=client, batch_size=2)
    assert [(r['loop'], r['index']) for r in on_dask] == \
        [(r['loop'], r['index']) for r in serial]
    assert all(_close(a['metrics'], b['metrics'])
               for a, b in zip(on_dask, serial, strict=True))


def dies_once(resp):
    """Kills its Dask worker the first time it measures kp = 26 (a marker
    file remembers), then measures as `systems.metrics`."""
    mark = Path(os.environ[MARK])
    if resp.params.get('kp') == 26.0 and not mark.exists():
        mark.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return systems.metrics(resp)


def test_a_worker_killed_mid_sweep_loses_and_duplicates_nothing(
        client, tmp_path):
    mark = Path(os.environ[MARK])
    path = tmp_path / 'study.db'
    records = sweep({'pid': LOOPS['pid']}, VARIANTS, TIMEPTS, V,
                    progress=False, executor=client, store=path,
                    measure=dies_once, batch_size=1)
    assert mark.exists()                      # a worker was killed
    assert [r['index'] for r in records] == list(range(len(VARIANTS)))
    assert all(r['ok'] for r in records)
    with sqlite3.connect(path) as db:
        assert db.execute('SELECT COUNT(*) FROM records').fetchone()[0] \
            == len(VARIANTS)
    serial = sweep({'pid': LOOPS['pid']}, VARIANTS, TIMEPTS, V,
                   progress=False, batch_size=1)
    assert all(_close(a['metrics'], b['metrics'])
               for a, b in zip(load_records(path), serial, strict=True))
