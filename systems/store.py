"""The SQLite store of a sweep's records: nothing half written, none twice.

One file holds any number of studies side by side.  A record (the result
of one run: its measure's value, or the error of a failed simulation) is
kept under its key, the hash of everything that determines it
(`systems.fingerprint`), written in a transaction of its own, so that a
killed process or a full disk never leaves half a record, and stored once
whatever the number of processes writing.  A study (one call of `sweep`)
lists its runs (loop, variant, key); a record shared by two studies is
stored once.  Tables: ``meta`` (format and schema), ``studies`` (name ->
content id), ``members`` (a study's runs), ``records`` (key -> result)
and ``claims`` (runs being computed: owner, host, pid and a heartbeat, so
that two processes sweeping the same study do not compute a run twice,
and a dead one's runs are taken over).

The file is in WAL mode with ``synchronous=NORMAL``: readers
(`load_records`) look while a study runs, and a commit costs tens of
microseconds.  A committed record survives a killed process; after a
power cut or an operating-system crash the last commits may be missing
(never half of one): those runs are done again.  WAL needs every writer
on the same machine: keep the store on a local disk (workers on other
machines never touch it; the process that called `sweep` writes).
"""

import json
import os
import socket
import sqlite3
import threading
import time
import uuid
from pathlib import Path
from typing import NamedTuple

__all__ = ['StoreError', 'Member', 'Result', 'Claim', 'Store',
           'open_store', 'decode_result', 'BUSY_TIMEOUT', 'HEARTBEAT',
           'STALE_AFTER']

_FORMAT, _SCHEMA = 'interlaced sweep store', '1'
_SQLITE_HEADER = b'SQLite format 3\x00'

#: Seconds a connection waits for another process's transaction.
BUSY_TIMEOUT = 60.0

#: Seconds between two refreshes of a sweeping process's claims.
HEARTBEAT = 5.0

#: A claim not refreshed for this long [s] is stale (its process is gone,
#: or stopped): another process takes its runs over.  On the claimer's
#: own machine a claim is stale as soon as its process is not running.
STALE_AFTER = 60.0

_TABLES = """
BEGIN IMMEDIATE;
CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS studies (name TEXT PRIMARY KEY,
    id TEXT NOT NULL, created REAL NOT NULL, description TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS members (study TEXT NOT NULL,
    position INTEGER NOT NULL, loop TEXT NOT NULL,
    variant INTEGER NOT NULL, key TEXT NOT NULL, label TEXT,
    factors TEXT NOT NULL, params TEXT NOT NULL,
    PRIMARY KEY (study, position));
CREATE TABLE IF NOT EXISTS records (key TEXT PRIMARY KEY,
    ok INTEGER NOT NULL CHECK (ok IN (0, 1)), error TEXT, metrics TEXT,
    path TEXT NOT NULL, seconds REAL, host TEXT, pid INTEGER,
    finished REAL NOT NULL, version TEXT);
CREATE TABLE IF NOT EXISTS claims (key TEXT PRIMARY KEY,
    owner TEXT NOT NULL, host TEXT NOT NULL, pid INTEGER NOT NULL,
    heartbeat REAL NOT NULL);
INSERT OR IGNORE INTO meta VALUES ('format', '{format}');
INSERT OR IGNORE INTO meta VALUES ('schema', '{schema}');
COMMIT;
"""

#: Most keys in one SQL statement (SQLite's variable limit is higher).
_BATCH = 500


class StoreError(ValueError):
    """A file that cannot serve as a sweep's store; the message says why."""


class Member(NamedTuple):
    """One run of a study: which loop and variant, under which key."""

    loop: str
    index: int
    key: str
    label: str
    factors: dict
    params: dict


class Result(NamedTuple):
    """What a run gave: its measure's value, or its simulation's error.

    ``path`` is the simulation path that ran it, ``seconds`` its time.
    """

    ok: bool
    error: str
    metrics: object
    path: str
    seconds: float = None


def _dumps(value):
    return json.dumps(value, allow_nan=True, separators=(',', ':'))


def _json_line(line):
    """Whether a file's first line is a JSON object (a JSON-lines file)."""
    try:
        return isinstance(json.loads(line.decode('utf-8')), dict)
    except (UnicodeDecodeError, ValueError):
        return False


def _kind(path):
    """'new', 'sqlite', or a StoreError for a file that is no store."""
    try:
        with open(path, 'rb') as file:
            first_line = file.readline(1 << 20)
    except FileNotFoundError:
        return 'new'
    except OSError as error:             # a directory, say
        raise StoreError(f"store '{path}' cannot be opened ({error})") \
            from error
    if first_line.startswith(_SQLITE_HEADER):
        return 'sqlite'
    if not first_line:
        return 'new'                 # an empty file: SQLite makes it one
    if _json_line(first_line):
        raise StoreError(
            f"'{path}' is a JSON-lines record file of the toolbox's former "
            "sweep, not a store: its records lack what determines them "
            "(time grid, set-point, solver, measure, ...) and cannot be "
            "reused. Give sweep another path (a new SQLite store); the "
            "old file stays as it is")
    raise StoreError(f"'{path}' is not a sweep store (not an SQLite "
                     "database): give sweep another path")


def _connect(path, readonly=False):
    if readonly:
        uri = f"{Path(path).resolve().as_uri()}?mode=ro"
        return sqlite3.connect(uri, uri=True, timeout=BUSY_TIMEOUT,
                               isolation_level=None)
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


def _wal(connection):
    """Switch to WAL, waiting while another process holds the file.

    Turning a new file to WAL needs it alone, and SQLite answers "busy"
    at once, without its busy handler: two processes creating one store
    at the same instant wait here in turn (up to `BUSY_TIMEOUT`).  By the
    error's result code; where Python gives none (before 3.11), any
    operational error is waited out until the timeout.
    """
    deadline = time.monotonic() + BUSY_TIMEOUT
    while True:
        try:
            connection.execute('PRAGMA journal_mode=WAL')
            return
        except sqlite3.OperationalError as error:
            code = getattr(error, 'sqlite_errorcode', _SQLITE_BUSY) & 0xFF
            if code not in (_SQLITE_BUSY, _SQLITE_LOCKED) or \
                    time.monotonic() > deadline:
                raise
            time.sleep(0.01)


def damaged(path, error):
    return StoreError(
        f"'{path}' is a damaged SQLite file (SQLite says: {error}); it "
        "cannot be read safely. Move it aside and give sweep a new store; "
        f"the command-line 'sqlite3 {path} .recover' may rescue records")


def open_store(path, readonly=False):
    """A checked connection to an existing or new store."""
    kind = _kind(path)
    if readonly and kind == 'new':
        raise FileNotFoundError(f"no store at '{path}'")
    connection = None
    try:
        connection = _connect(path, readonly)
        check = connection.execute('PRAGMA quick_check').fetchone()[0]
        if check != 'ok':
            raise sqlite3.DatabaseError(check)
        tables = {row[0] for row in connection.execute(
            "SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not tables and not readonly:
            connection.executescript(_TABLES.format(format=_FORMAT,
                                                    schema=_SCHEMA))
            tables = {'meta'}
        meta = dict(connection.execute('SELECT name, value FROM meta')) \
            if 'meta' in tables else {}
    except sqlite3.Error as error:
        if connection is not None:
            connection.close()
        if isinstance(error, sqlite3.OperationalError):  # no such folder
            raise StoreError(f"store '{path}' cannot be opened or written "
                             f"({error})") from error
        raise damaged(path, error) from error
    if meta.get('format') != _FORMAT:
        connection.close()
        raise StoreError(f"'{path}' is an SQLite database of something "
                         "else, not a sweep store: give sweep another path")
    if meta.get('schema') != _SCHEMA:
        connection.close()
        raise StoreError(f"'{path}' is a sweep store of schema "
                         f"{meta.get('schema')}, this toolbox writes schema "
                         f"{_SCHEMA}: give sweep another path")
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
        except sqlite3.Error as error:
            db.close()
            raise StoreError(f"store '{self.path}' cannot be written "
                             f"({error})") from error
        finally:
            if db.in_transaction:
                db.execute('ROLLBACK')

    def register(self, name, study_id, members, description):
        """Record a study's runs under `name` (replacing its former runs)."""
        with _Transaction(self._connection) as db:
            old = db.execute('SELECT id FROM studies WHERE name = ?',
                             (name,)).fetchone()
            if old is None or old[0] != study_id:   # new, or redefined
                db.execute(
                    'INSERT OR REPLACE INTO studies VALUES (?, ?, ?, ?)',
                    (name, study_id, time.time(), _dumps(description)))
            if old is not None and old[0] != study_id:
                db.execute('DELETE FROM members WHERE study = ? AND NOT '
                           'EXISTS (SELECT 1 FROM studies WHERE id = ?)',
                           (old[0], old[0]))
            db.executemany(
                'INSERT OR IGNORE INTO members '
                'VALUES (?, ?, ?, ?, ?, ?, ?, ?)',
                [(study_id, position, m.loop, m.index, m.key, m.label,
                  _dumps(m.factors), _dumps(m.params))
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

    def write(self, key, result, replace=False):
        """Store one record, in a transaction of its own.

        Returns whether it was stored (False: another process stored the
        same run first, and its record stands).  Its claim goes with
        `release` (a claim on a stored run is void anyway).
        """
        verb = 'INSERT OR REPLACE' if replace else 'INSERT OR IGNORE'
        with _Transaction(self._connection) as db:
            return db.execute(
                f'{verb} INTO records VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)',
                (key, int(result.ok), result.error, _dumps(result.metrics),
                 result.path, result.seconds, self.host, self.pid,
                 time.time(), _version())).rowcount == 1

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
        """Release this process's remaining claims and close the file."""
        self._stop.set()
        if self._beat is not None:
            self._beat.join()
        try:
            self._connection.execute('DELETE FROM claims WHERE owner = ?',
                                     (self.owner,))
        finally:
            self._connection.close()


def _version():
    from .fingerprint import toolbox_version
    return toolbox_version()


def decode_result(path, key, ok, error, metrics, run_path, seconds):
    try:
        if ok not in (0, 1):
            raise ValueError(f"ok is {ok!r}")
        value = json.loads(metrics) if metrics is not None else None
        if not isinstance(run_path, str):
            raise ValueError(f"path is {run_path!r}")
        if ok and error is not None or not ok and not isinstance(error, str):
            raise ValueError("ok and error disagree")
    except (ValueError, TypeError) as problem:
        return StoreError(f"store '{path}': record {key[:12]} is corrupt "
                          f"({problem})")
    return Result(bool(ok), error, value, run_path, seconds)
