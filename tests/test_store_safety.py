"""The store never harms what it is given, nor hides what it knows.

Another application's database is refused with its bytes unchanged; a
finished study is read from a read-only folder without a file written
there; a store that cannot be written is named; a failure to close the
store never replaces the error that stopped a sweep.

The tests run as root in CI, whom the system lets write anything: a
file or folder without write permission bits counts as read-only all
the same (`systems.sweeps.storefile.writable`), and the tests that only
``os.access`` would tell are run with it patched.
"""

import os
import sqlite3
import stat
from pathlib import Path

import pytest

import systems
import systems.sweeps.store
from systems import (
    StoreError,
    load_records,
    sweep,
)
from systems.sweeps.store import Store

TIMEPTS, V = systems.setpoint_steps([0.5], hold=0.5)
PID = {'pid': systems.pid_loop()}
KP = [{'kp': kp} for kp in (20.0, 22.0, 24.0)]

#: Header bytes 18 and 19: the file format's write and read versions,
#: 1 with a rollback journal, 2 with a write-ahead log.
LEGACY, WAL = b'\x01\x01', b'\x02\x02'


def final_theta(resp):
    return {'final_theta': float(resp.outputs['theta'][-1])}


def _versions(path):
    return Path(path).read_bytes()[18:20]


def _folder(path):
    """The folder's files and their bytes."""
    return {p.name: p.read_bytes() for p in Path(path).iterdir()}


@pytest.fixture
def read_only(tmp_path):
    """Make a folder read-only (mode 0o555) for the test's duration."""
    folders = []

    def make(folder):
        folder.chmod(0o555)
        folders.append(folder)

    yield make
    for folder in folders:
        folder.chmod(0o755)


def _no_write_access(monkeypatch, *paths):
    """`os.access` answers as for another user: `paths` not writable."""
    access = os.access
    refused = {str(Path(p).resolve()) for p in paths}

    def fake(path, mode, *args, **kwargs):
        if mode & os.W_OK and str(Path(path).resolve()) in refused:
            return False
        return access(path, mode, *args, **kwargs)

    monkeypatch.setattr(os, 'access', fake)


def _other_application(path, journal, user_version=0, tables=True):
    with sqlite3.connect(path) as db:
        db.execute(f'PRAGMA journal_mode={journal}')
        if user_version:
            db.execute(f'PRAGMA user_version={user_version}')
        if tables:
            db.execute('CREATE TABLE accounts (name TEXT, balance REAL)')
            db.execute("INSERT INTO accounts VALUES ('ada', 12.5)")
    db.close()


@pytest.mark.parametrize('journal, user_version, tables', [
    ('DELETE', 0, True), ('WAL', 0, True), ('DELETE', 7, False)],
    ids=['rollback journal', 'write-ahead log', 'no tables, its version'])
def test_another_applications_database_is_refused_unchanged(
        tmp_path, journal, user_version, tables):
    path = tmp_path / 'accounts.db'
    _other_application(path, journal, user_version, tables)
    before = path.read_bytes()
    for call in (lambda: sweep(PID, KP[:1], TIMEPTS, V, progress=False,
                               store=path, measure=final_theta),
                 lambda: load_records(path)):
        with pytest.raises(StoreError, match='something else') as info:
            call()
        assert str(path) in str(info.value)
        assert path.read_bytes() == before       # header bytes 18, 19 too
    assert _versions(path) == (WAL if journal == 'WAL' else LEGACY)
    if journal == 'DELETE':                      # nothing made beside it
        assert sorted(_folder(tmp_path)) == ['accounts.db']


def test_a_finished_study_is_read_from_a_read_only_folder(tmp_path,
                                                         read_only):
    folder = tmp_path / 'media'
    folder.mkdir()
    path = folder / 'study.db'
    records = sweep(PID, KP, TIMEPTS, V, progress=False, store=path,
                    measure=final_theta)
    # Closed by its last user: a rollback journal, nothing beside it.
    assert _versions(path) == LEGACY and sorted(_folder(folder)) == [
        'study.db']
    read_only(folder)
    before = _folder(folder)
    assert load_records(path) == records
    assert _folder(folder) == before


def test_the_last_store_to_close_turns_it_back_to_a_rollback_journal(
        tmp_path):
    path = tmp_path / 'study.db'
    first, second = Store(path), Store(path)
    first.close()                                 # the other has it open
    assert _versions(path) == WAL
    second.close()
    assert _versions(path) == LEGACY
    assert sorted(_folder(tmp_path)) == ['study.db']


def _left_in_wal_mode(path):
    """A store whose file still says WAL, without -wal or -shm beside it
    (closed by a process that could not switch it back)."""
    records = sweep(PID, KP, TIMEPTS, V, progress=False, store=path,
                    measure=final_theta)
    db = sqlite3.connect(path)
    db.execute('PRAGMA journal_mode=WAL')
    db.close()
    assert _versions(path) == WAL
    return records


@pytest.mark.parametrize('how', ['mode 0o555', 'os.access'])
def test_a_store_left_in_wal_mode_is_read_in_a_read_only_folder(
        tmp_path, read_only, monkeypatch, how):
    """SQLite's read-only connection would make the -shm index beside the
    file (where the system lets it, as for root) or fail; the store is
    read ``immutable=1`` there instead, nothing written."""
    folder = tmp_path / 'media'
    folder.mkdir()
    path = folder / 'study.db'
    records = _left_in_wal_mode(path)
    if how == 'os.access':
        _no_write_access(monkeypatch, folder)
    else:
        read_only(folder)
    before = _folder(folder)
    assert load_records(path) == records
    assert _folder(folder) == before


def test_commits_left_in_a_log_without_its_index_are_not_read_past(
        tmp_path, read_only):
    """A WAL file with its -wal (holding commits) but not its -shm, in a
    read-only folder: reading it immutable would miss the commits."""
    source, copy = tmp_path / 'study.db', tmp_path / 'media'
    _left_in_wal_mode(source)
    copy.mkdir()
    db = sqlite3.connect(source, isolation_level=None)
    db.execute('PRAGMA wal_autocheckpoint=0')
    db.execute("INSERT INTO meta VALUES ('late', 'commit')")
    for name in ('study.db', 'study.db-wal'):    # copied as they are
        (copy / name).write_bytes((tmp_path / name).read_bytes())
    db.close()
    assert (copy / 'study.db-wal').stat().st_size > 0
    read_only(copy)
    with pytest.raises(StoreError, match=r"study\.db-wal") as info:
        load_records(copy / 'study.db')
    assert 'writable folder' in str(info.value)


@pytest.mark.parametrize('how', ['mode 0o444', 'os.access'])
def test_a_read_only_store_is_named_when_a_sweep_would_write(
        tmp_path, monkeypatch, how):
    path = tmp_path / 'study.db'
    records = sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
                    measure=final_theta)
    if how == 'os.access':
        _no_write_access(monkeypatch, path)
    else:
        path.chmod(stat.S_IRUSR | stat.S_IRGRP | stat.S_IROTH)
    before = path.read_bytes()
    with pytest.raises(StoreError, match='is read-only') as info:
        sweep(PID, KP, TIMEPTS, V, progress=False, store=path,
              measure=final_theta)
    assert str(path) in str(info.value)
    assert load_records(path) == records          # reading still works
    assert path.read_bytes() == before


def test_a_read_only_folder_is_named_before_a_new_store_is_made(
        tmp_path, read_only):
    read_only(tmp_path)
    with pytest.raises(StoreError, match='folder .* is read-only'):
        sweep(PID, KP[:1], TIMEPTS, V, progress=False,
              store=tmp_path / 'new.db', measure=final_theta)
    assert _folder(tmp_path) == {}


def _fails_second(resp):
    if _fails_second.calls:
        raise ArithmeticError('the measure fails on the second run')
    _fails_second.calls += 1
    return final_theta(resp)


def test_a_failure_to_close_is_attached_to_the_sweeps_error(tmp_path,
                                                            monkeypatch):
    """The disk fills: the store cannot be closed after a sweep stopped.
    The error that stopped it (the measure's, saying what finished, and
    where) is raised, the close's failure attached to it."""
    close = Store.close

    def full_disk(self):
        close(self)
        raise sqlite3.OperationalError('disk I/O error')

    monkeypatch.setattr(Store, 'close', full_disk)
    _fails_second.calls = 0
    path = tmp_path / 'study.db'
    with pytest.raises(ArithmeticError, match='fails on the second') as \
            info:
        sweep(PID, KP, TIMEPTS, V, progress=False, store=path,
              measure=_fails_second, batch_size=1)
    error = info.value              # the measure's own error, as it is
    assert type(error) is ArithmeticError
    assert error.stopped_sweep.finished == 1
    assert str(path) in error.stopped_sweep.where
    assert isinstance(error.close_error, sqlite3.OperationalError)
    assert any('disk I/O error' in note and str(path) in note
               for note in error.__notes__)
    monkeypatch.undo()
    assert len(load_records(path)) == 1


def test_a_failure_to_close_after_a_finished_sweep_names_the_store(
        tmp_path, monkeypatch):
    def failing(connection):
        raise sqlite3.OperationalError('disk I/O error')

    monkeypatch.setattr(systems.sweeps.store, '_settle', failing)
    path = tmp_path / 'study.db'
    with pytest.raises(StoreError, match='disk I/O error') as info:
        sweep(PID, KP[:2], TIMEPTS, V, progress=False, store=path,
              measure=final_theta)
    assert str(path) in str(info.value)
    monkeypatch.undo()
    assert len(load_records(path)) == 2            # every record kept
