"""A sweep store's file: its format, and what a given file is, read-only.

The format: the tables (`TABLES`), a study's runs (`Member`) and a
record's result (`Result`, `decode_result`).  One record per key
(``records``' primary key), one member per run of a study (a loop and a
variant: ``member_runs``, a unique index): a store never holds two
records for one run of one study, and `load_records` has none to drop.
The script only adds what is missing, so that a writer applies it to
every store it opens.

Before `systems.sweeps.store` writes anything or sets any pragma, it looks at
the file read-only: `kind` reads its first bytes (a JSON-lines record
file of the former sweep, or any file that is not SQLite, is refused),
and `identify` reads its schema through a read-only connection
(`reader_uri`): another application's database is refused exactly as it
was given, its bytes untouched (SQLite's header says which journal it
keeps; a store's writer would turn it to WAL).  Only a store of this
toolbox, or a new or empty file, is then opened for writing, and only
where the file and its folder can be written (`check_writable`: SQLite
writes its journal beside the file).

A file or folder without any write permission bit counts as read-only
even where the system would let its user write it (root): a store
marked read-only is never written.
"""

import json
import os
import sqlite3
import stat
from pathlib import Path
from typing import NamedTuple

from systems.errors import StoreError

__all__ = ['StoreError', 'Member', 'Result', 'kind', 'identify',
           'reader_uri', 'writable', 'check_writable', 'damaged',
           'decode_result', 'dumps', 'FORMAT', 'SCHEMA', 'TABLES']

FORMAT, SCHEMA = 'interlaced sweep store', '1'
_SQLITE_HEADER = b'SQLite format 3\x00'

_SCRIPT = """
BEGIN IMMEDIATE;
CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS studies (name TEXT PRIMARY KEY,
    id TEXT NOT NULL, created REAL NOT NULL, description TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS members (study TEXT NOT NULL,
    position INTEGER NOT NULL, loop TEXT NOT NULL,
    variant INTEGER NOT NULL, key TEXT NOT NULL, label TEXT,
    factors TEXT NOT NULL, params TEXT NOT NULL,
    PRIMARY KEY (study, position));
CREATE UNIQUE INDEX IF NOT EXISTS member_runs ON members (study, loop,
    variant);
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

#: The script that makes a new store's tables and indexes (and adds the
#: missing ones to an older store of the same schema).
TABLES = _SCRIPT.format(format=FORMAT, schema=SCHEMA)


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


def dumps(value):
    """A value as the store's JSON text (NaN and infinities kept)."""
    return json.dumps(value, allow_nan=True, separators=(',', ':'))


#: The file format's write and read versions (header bytes 18, 19): 2
#: where the file keeps a write-ahead log.
_WAL_VERSION = 2



def _json_line(line):
    """Whether a file's first line is a JSON object (a JSON-lines file)."""
    try:
        return isinstance(json.loads(line.decode('utf-8')), dict)
    except (UnicodeDecodeError, ValueError):
        return False


def kind(path):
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


def writable(path):
    """Whether `path` (a file or folder) may be written: the system lets
    this process write it, and its mode has a write bit (see the notes)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return os.access(path, os.W_OK) and bool(mode & (stat.S_IWUSR
                                                     | stat.S_IWGRP
                                                     | stat.S_IWOTH))


def _keeps_wal(path):
    with open(path, 'rb') as file:
        header = file.read(20)
    return _WAL_VERSION in header[18:20]


def reader_uri(path):
    """The URI of a read-only SQLite connection to `path` that writes
    nothing, in any folder.

    ``mode=ro``, except for a file in WAL mode without its shared-memory
    index (``-shm``) in a folder that cannot be written (read-only media,
    a finished study copied without it): SQLite cannot make the index
    there, and the file is opened ``immutable=1`` (no locks, no index;
    nobody can be writing it, since a writer makes the index).  Where a
    write-ahead log (``-wal``) with commits lies beside it, immutable
    reading would miss them: refused.

    Raises
    ------
    StoreError
        For that last case, naming the file and the way out.
    """
    path = Path(path).resolve()
    uri = path.as_uri()
    if not _keeps_wal(path) or Path(f'{path}-shm').exists() or \
            writable(path.parent):
        return f'{uri}?mode=ro'
    log = Path(f'{path}-wal')
    if log.exists() and log.stat().st_size > 0:
        raise StoreError(
            f"store '{path}' cannot be read in its read-only folder: its "
            f"last commits are in '{log.name}', which SQLite reads only "
            "with its index (-shm) or a folder it can write. Copy the "
            "store and its -wal file to a writable folder and read it there")
    return f'{uri}?mode=ro&immutable=1'


def identify(connection, path):
    """'empty' (an SQLite file with nothing in it) or 'store' (one of
    this toolbox's schema); a StoreError for anything else.  Reads only.

    Raises
    ------
    sqlite3.DatabaseError
        For a damaged file (see `damaged`).
    StoreError
        For another application's database (tables of its own, or an
        application id or user version set), or a store of another
        schema.
    """
    check = connection.execute('PRAGMA quick_check').fetchone()[0]
    if check != 'ok':
        raise sqlite3.DatabaseError(check)
    tables = {row[0] for row in connection.execute(
        "SELECT name FROM sqlite_master WHERE type = 'table'")}
    objects = connection.execute(
        'SELECT COUNT(*) FROM sqlite_master').fetchone()[0]
    marks = [connection.execute(f'PRAGMA {name}').fetchone()[0]
             for name in ('application_id', 'user_version')]
    if not objects and not any(marks):
        return 'empty'
    meta = dict(connection.execute('SELECT name, value FROM meta')) \
        if 'meta' in tables else {}
    if meta.get('format') != FORMAT:
        raise StoreError(f"'{path}' is an SQLite database of something "
                         "else, not a sweep store: give sweep another path "
                         "(the file was left as it is)")
    if meta.get('schema') != SCHEMA:
        raise StoreError(f"'{path}' is a sweep store of schema "
                         f"{meta.get('schema')}, this toolbox writes schema "
                         f"{SCHEMA}: give sweep another path")
    return 'store'


def check_writable(path):
    """Refuse, before any write, a store that cannot be written.

    Raises
    ------
    StoreError
        For a read-only file (see the notes), a folder that is missing or
        read-only (SQLite writes its journal beside the file).
    """
    folder = Path(path).resolve().parent
    way_out = ("load_records reads it as it is; give sweep a writable "
               "copy to compute runs")
    if os.path.exists(path) and not writable(path):
        raise StoreError(f"store '{path}' is read-only: a sweep writes its "
                         f"study and records there. {way_out}")
    if not folder.is_dir():
        raise StoreError(f"store '{path}' cannot be created: there is no "
                         f"folder '{folder}'")
    if not writable(folder):
        raise StoreError(f"store '{path}' cannot be written: its folder "
                         f"'{folder}' is read-only, and SQLite writes its "
                         f"journal beside the store. {way_out}")


def damaged(path, error):
    return StoreError(
        f"'{path}' is a damaged SQLite file (SQLite says: {error}); it "
        "cannot be read safely. Move it aside and give sweep a new store; "
        f"the command-line 'sqlite3 {path} .recover' may rescue records")


def decode_result(path, key, ok, error, metrics, run_path, seconds):
    """A record's row as a `Result`, or the `StoreError` saying it is
    corrupt (edited by hand, say)."""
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
