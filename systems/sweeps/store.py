"""The SQLite store of a sweep's records: nothing half written, none twice.

One file holds any number of studies side by side.  A record (the result
of one run: its measure's value, or the error of a failed simulation) is
kept under its key, the hash of everything that determines it
(`systems.sweeps.fingerprint`); the records of a task (the runs a worker
computed together, 64 at most) are written in one transaction, so that a
killed process or a full disk never leaves half a record, and stored once
whatever the number of processes writing.  A study (one call of `sweep`)
lists its runs (loop, variant, key); a record shared by two studies is
stored once.  Tables: ``meta`` (format and schema), ``studies`` (name ->
content id), ``members`` (a study's runs), ``records`` (key -> result)
and ``claims`` (runs being computed: owner, host, pid and a heartbeat, so
that two processes sweeping the same study do not compute a run twice,
and a dead one's runs are taken over).

While a sweep writes it the file is in WAL mode with
``synchronous=NORMAL``: readers (`load_records`) look while a study
runs, and a commit costs tens of microseconds.  A committed record
survives a killed process; after a power cut or an operating-system
crash the last commits may be missing (never half of one): those runs
are done again.  WAL needs every writer on the same machine: keep the
store on a local disk (workers on other machines never touch it; the
process that called `sweep` writes).

Nothing is written to a file before it is known to be a store, a new
file or an empty one (`systems.sweeps.storefile` looks read-only): another
application's database is refused with its bytes as they were.  A file
or folder that cannot be written, or has no write permission bit, gives
a `StoreError` naming it before any run.  A finished study is readable
from read-only media: the last connection to close a store (`Store.
close`, when no other process has the file open) turns it back to a
rollback journal, so that it needs nothing beside it; a store left in
WAL mode without its ``-shm`` index in a read-only folder is read
``immutable=1`` (`storefile.reader_uri`).  A failure to close a store
after a sweep failed is attached to the sweep's error (`close_after`),
never raised in its place.
"""

import os
import socket
import sqlite3
import threading
import time
import uuid
from typing import NamedTuple

from systems.sweeps import storefile
from systems.sweeps.fingerprint import toolbox_version
from systems.sweeps.storefile import (
    TABLES,
    Member,
    Result,
    StoreError,
    check_writable,
    damaged,
    decode_result,
    dumps,
    identify,
    reader_uri,
)

__all__ = ['StoreError', 'Member', 'Result', 'Claim', 'Store',
           'open_store', 'close_after', 'decode_result', 'BUSY_TIMEOUT',
           'HEARTBEAT', 'STALE_AFTER']

#: Seconds a connection waits for another process's transaction.
BUSY_TIMEOUT = 60.0

#: Seconds between two refreshes of a sweeping process's claims.
HEARTBEAT = 5.0

#: A claim not refreshed for this long [s] is stale (its process is gone,
#: or stopped): another process takes its runs over.  On the claimer's
#: own machine a claim is stale as soon as its process is not running.
STALE_AFTER = 60.0

#: Most keys in one SQL statement (SQLite's variable limit is higher).
_BATCH = 500


def _connect(path, readonly=False):
    if readonly:
        return sqlite3.connect(reader_uri(path), uri=True,
                               timeout=BUSY_TIMEOUT, isolation_level=None)
    connection = sqlite3.connect(path, timeout=BUSY_TIMEOUT,
                                 isolation_level=None)
    try:
        _wal(connection)
        connection.execute('PRAGMA synchronous=NORMAL')
    except sqlite3.Error:
        connection.close()
        raise
    return connection


#: SQLite's result codes of a database another connection holds.
_SQLITE_BUSY, _SQLITE_LOCKED = 5, 6


def _held(error):
    """Whether an operational error says another connection holds the
    file (by its result code; where Python gives none, before 3.11, any
    operational error counts)."""
    code = getattr(error, 'sqlite_errorcode', _SQLITE_BUSY) & 0xFF
    return code in (_SQLITE_BUSY, _SQLITE_LOCKED)


def _wal(connection):
    """Switch to WAL, waiting while another process holds the file.

    Turning a new file to WAL needs it alone, and SQLite answers "busy"
    at once, without its busy handler: two processes creating one store
    at the same instant wait here in turn (up to `BUSY_TIMEOUT`).
    """
    deadline = time.monotonic() + BUSY_TIMEOUT
    while True:
        try:
            connection.execute('PRAGMA journal_mode=WAL')
            return
        except sqlite3.OperationalError as error:
            if not _held(error) or time.monotonic() > deadline:
                raise
            time.sleep(0.01)


def _settle(connection):
    """Back to a rollback journal, if no other connection has the file
    open (else the last one to close does it): see the module notes."""
    connection.execute('PRAGMA busy_timeout = 0')
    try:
        connection.execute('PRAGMA journal_mode=DELETE')
    except sqlite3.OperationalError as error:
        if not _held(error):
            raise


def _refused(path, error):
    if isinstance(error, sqlite3.OperationalError):  # no such folder
        return StoreError(f"store '{path}' cannot be opened or written "
                          f"({error})")
    return damaged(path, error)


def open_store(path, readonly=False):
    """A checked connection to an existing or new store.

    The file is looked at read-only first (`systems.sweeps.storefile`): nothing
    is written to, and no pragma set on, a file that is not a store.
    """
    found = storefile.kind(path)
    if readonly and found == 'new':
        raise FileNotFoundError(f"no store at '{path}'")
    if found == 'sqlite':
        reader = None
        try:
            reader = _connect(path, readonly=True)
            found = identify(reader, path)
        except sqlite3.Error as error:
            raise _refused(path, error) from error
        finally:
            if reader is not None and not (readonly and found == 'store'):
                reader.close()
        if readonly:
            if found != 'store':
                raise StoreError(f"'{path}' is an empty SQLite database, "
                                 "not a sweep store: it holds no records")
            return reader
    check_writable(path)
    connection = None
    try:
        connection = _connect(path)
        connection.executescript(TABLES)     # what is missing, if any
    except sqlite3.Error as error:
        if connection is not None:
            connection.close()
        raise _refused(path, error) from error
    return connection


def _alive(pid):
    """Whether process `pid` of this machine runs (signal 0 checks only;
    on Windows os.kill would end it: there only heartbeats tell)."""
    if os.name == 'nt':
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class _Transaction:
    """``with _Transaction(connection):`` BEGIN IMMEDIATE ... COMMIT."""

    def __init__(self, connection):
        self.connection = connection

    def __enter__(self):
        self.connection.execute('BEGIN IMMEDIATE')
        return self.connection

    def __exit__(self, kind, error, traceback):
        if kind is None:
            try:
                self.connection.execute('COMMIT')
                return
            except sqlite3.Error:        # a full disk, say: nothing kept
                self._rollback()
                raise
        self._rollback()

    def _rollback(self):
        # SQLite rolls some failures (a full disk) back by itself.
        if self.connection.in_transaction:
            self.connection.execute('ROLLBACK')


class Claim(NamedTuple):
    """Keys of a claim: granted to us, already done, held by others."""

    granted: list
    done: list
    held: list


class Store:
    """A sweep's open store (one per `sweep` call; see the module notes).

    Parameters
    ----------
    path : str or path
        The SQLite file; created if missing.

    Raises
    ------
    StoreError
        For a file that is not a store (a JSON-lines record file of the
        former sweep, another SQLite database, any other file), a damaged
        one, or one that cannot be written.
    """

    def __init__(self, path):
        self.path = str(path)
        self.owner = uuid.uuid4().hex
        self.host, self.pid = socket.gethostname(), os.getpid()
        self._connection = open_store(self.path)
        self._stop = threading.Event()
        self._beat = None
        db = self._connection
        try:                              # can we write? (rolled back)
            db.execute('BEGIN IMMEDIATE')
            db.execute("INSERT OR REPLACE INTO meta VALUES ('probe', '')")
            db.execute('ROLLBACK')
        except sqlite3.Error as error:
            db.close()                    # a transaction left goes with it
            raise StoreError(f"store '{self.path}' cannot be written "
                             f"({error})") from error

    def register(self, name, study_id, members, description):
        """Record a study's runs under `name` (replacing its former runs).

        Raises
        ------
        StoreError
            Naming the store, when it cannot be written (a full disk).
        """
        try:
            self._register(name, study_id, members, description)
        except sqlite3.Error as error:
            raise StoreError(f"store '{self.path}': the study {name!r} "
                             f"could not be recorded ({error})") from error

    def _register(self, name, study_id, members, description):
        with _Transaction(self._connection) as db:
            old = db.execute('SELECT id FROM studies WHERE name = ?',
                             (name,)).fetchone()
            if old is None or old[0] != study_id:   # new, or redefined
                db.execute(
                    'INSERT OR REPLACE INTO studies VALUES (?, ?, ?, ?)',
                    (name, study_id, time.time(), dumps(description)))
            if old is not None and old[0] != study_id:
                db.execute('DELETE FROM members WHERE study = ? AND NOT '
                           'EXISTS (SELECT 1 FROM studies WHERE id = ?)',
                           (old[0], old[0]))
            db.executemany(
                'INSERT OR IGNORE INTO members '
                'VALUES (?, ?, ?, ?, ?, ?, ?, ?)',
                [(study_id, position, m.loop, m.index, m.key, m.label,
                  dumps(m.factors), dumps(m.params))
                 for position, m in enumerate(members)])

    def _select(self, db, sql, keys):
        rows = []
        keys = list(keys)
        for start in range(0, len(keys), _BATCH):
            part = keys[start:start + _BATCH]
            marks = ','.join('?' * len(part))
            rows += db.execute(sql.format(marks), part).fetchall()
        return rows

    def claim(self, keys, redo=()):
        """Claim runs to compute: those neither done nor claimed by others.

        A claim of a process that is gone (not refreshed for `STALE_AFTER`
        seconds, or not running on this machine) is taken over.  Keys in
        `redo` (corrupt records) count as not done.
        """
        keys, now = list(dict.fromkeys(keys)), time.time()
        with _Transaction(self._connection) as db:
            done = {row[0] for row in self._select(
                db, 'SELECT key FROM records WHERE key IN ({})', keys)}
            done -= set(redo)
            claims = {row[0]: row[1:] for row in self._select(
                db, 'SELECT key, owner, host, pid, heartbeat FROM claims '
                'WHERE key IN ({})', keys)}
            granted, held = [], []
            for key in keys:
                if key in done:
                    continue
                owner, host, pid, beat = claims.get(key, (None,) * 4)
                if owner is None or owner == self.owner or now - beat > \
                        STALE_AFTER or (host == self.host and not _alive(pid)):
                    granted.append(key)
                else:
                    held.append(key)
            db.executemany(
                'INSERT OR REPLACE INTO claims VALUES (?, ?, ?, ?, ?)',
                [(key, self.owner, self.host, self.pid, now)
                 for key in granted])
        self._start_heartbeat()
        return Claim(granted, [k for k in keys if k in done], held)

    def _start_heartbeat(self):
        if self._beat is not None:
            return

        def beat():
            connection = _connect(self.path)
            try:
                while not self._stop.wait(HEARTBEAT):
                    try:
                        connection.execute(
                            'UPDATE claims SET heartbeat = ? WHERE owner = ?',
                            (time.time(), self.owner))
                    except sqlite3.OperationalError:
                        pass            # busy: the next beat refreshes
            finally:
                connection.close()

        self._beat = threading.Thread(target=beat, daemon=True,
                                      name='sweep-store-heartbeat')
        self._beat.start()

    def write(self, results, replace=()):
        """Store records, all in one transaction (a task's: all of them
        or, where the disk is full, none).

        `results` maps each key to its `Result`; a key in `replace`
        replaces a record there (a corrupt one), any other is stored
        only where none is (another process may have stored the same run
        first: its record stands).  Returns the keys stored.  Their
        claims go with `release` (a claim on a stored run is void
        anyway).
        """
        now, version = time.time(), toolbox_version()
        stored = []
        with _Transaction(self._connection) as db:
            for key, result in results.items():
                verb = 'INSERT OR REPLACE' if key in replace else \
                    'INSERT OR IGNORE'
                if db.execute(
                        f'{verb} INTO records VALUES (?, ?, ?, ?, ?, ?, ?, '
                        '?, ?, ?)',
                        (key, int(result.ok), result.error,
                         dumps(result.metrics), result.path, result.seconds,
                         self.host, self.pid, now, version)).rowcount == 1:
                    stored.append(key)
        return stored

    def release(self, keys):
        """Give up this process's claims on `keys` (done, or not to do)."""
        with _Transaction(self._connection) as db:
            self._select(db, 'DELETE FROM claims WHERE key IN ({}) AND '
                         f"owner = '{self.owner}'", keys)

    def results(self, keys):
        """The stored results of `keys`: key -> `Result` or `StoreError`.

        A record that cannot be decoded (edited by hand, say) gives the
        `StoreError` that says so, in its place.
        """
        rows = self._select(
            self._connection, 'SELECT key, ok, error, metrics, path, seconds '
            'FROM records WHERE key IN ({})', keys)
        return {row[0]: decode_result(self.path, *row) for row in rows}

    def close(self):
        """Release this process's remaining claims and close the file.

        The last connection to the file turns it back to a rollback
        journal (see the module notes).

        Raises
        ------
        StoreError
            Naming the store, when it cannot be written (a full disk):
            every record written stays; the claims left are taken over
            once this process has ended.
        """
        self._stop.set()
        if self._beat is not None:
            self._beat.join()
        try:
            self._connection.execute('DELETE FROM claims WHERE owner = ?',
                                     (self.owner,))
            _settle(self._connection)
        except sqlite3.Error as error:
            raise StoreError(f"store '{self.path}' could not be closed "
                             f"cleanly ({error}): every record written is "
                             "kept") from error
        finally:
            self._connection.close()


def close_after(store, error):
    """Close `store` after `error` stopped a sweep; `error` stays the one
    to raise.  A failure to close is attached to it (``close_error``, and
    a note naming the store), never raised in its place."""
    try:
        store.close()
    except Exception as problem:
        error.close_error = problem
        if hasattr(error, 'add_note'):              # Python 3.11 on
            error.add_note(f"Closing the store '{store.path}' failed too: "
                           f"{type(problem).__name__}: {problem}")
