"""Where generated modules live, and how they are safely written and run.

`module_for(plan)` gives the generated module of a loop plan.  Its text
is generated here, always: the file in the cache folder
(``interlaced_loop_<digest>.py``) is only where numba keeps its machine
code (numba's index is keyed by that file's time stamp), so the file is
rewritten, atomically, whenever its bytes are not exactly the text (empty,
cut short, garbage or planted by someone else), and what runs is the
text, never the file.

The folder (`cache_folder`) must be private: it is created with mode
0700, and refused, with one warning and compilation without the cache,
where another user owns it, others may write it, or it (or numba's
``__pycache__`` in it) holds another user's files: numba's cache files
are pickles, and whoever can write them runs code in our process.  A folder
that cannot be written is warned about once and the run goes on without
the cache.  One structure is compiled once when threads (a lock per
module) or processes (an OS lock on a file beside the module) ask for it
at once, and a module is given out only after it has run.
"""

import os
import pathlib
import sys
import tempfile
import threading
import time
import warnings
from contextlib import ExitStack, contextmanager

from systems.simulation.compiled import codegen, kernels

__all__ = ['cache_folder', 'module_for', 'empty_folder', 'file_lock',
           'PREFIX']

#: The name of every generated module starts so (and its files in the
#: folder, numba's included).
PREFIX = 'interlaced_loop_'

#: Temporary files older than this (seconds) are a killed writer's.
_STALE = 600.0

_warned = set()          # folders warned about, once per process each
_locks = {}              # module name -> threading.Lock
_done = {}               # module name -> module that has run
_failed = {}             # module name -> KernelCompileError
_guard = threading.Lock()


def _problem(folder):
    """Why `folder` (an existing directory) is not private, or None."""
    info = folder.stat()
    # Windows has no getuid, and st_mode there does not reflect who may
    # write (ACLs do; a user's profile and temporary folder are private
    # by theirs): no check is possible, none is made.
    if not hasattr(os, 'getuid'):
        return None
    if info.st_uid != os.getuid():
        return f"it is owned by another user (uid {info.st_uid})"
    if info.st_mode & 0o022:
        return (f"others may write to it (mode "
                f"{info.st_mode & 0o777:04o}; chmod go-w to use it)")
    # Files left by another user while the folder was open to others.
    with os.scandir(folder) as entries:
        for entry in entries:
            owner = entry.stat(follow_symlinks=False).st_uid
            if owner != info.st_uid:
                return (f"it holds '{entry.name}', owned by another user "
                        f"(uid {owner}; remove it to use the folder)")
    return None


def _warn_once(folder, why):
    if str(folder) not in _warned:
        _warned.add(str(folder))
        warnings.warn(f"interlaced's cache folder '{folder}' is not used: "
                      f"{why}; loops compile without the cache (a few "
                      "seconds per loop structure in every process)",
                      stacklevel=4)


def _fallback():
    """The per-user folder under the system's temporary folder."""
    try:
        user = str(os.getuid())
    except AttributeError:                       # Windows
        import getpass
        user = getpass.getuser()
    return pathlib.Path(tempfile.gettempdir()) / f"interlaced-cache-{user}"


def _folder():
    """The folder given or defaulted, and whether it was given."""
    given = os.environ.get('INTERLACED_CACHE')
    if given:
        return pathlib.Path(given), True
    return pathlib.Path.home() / '.cache' / 'interlaced', False


def _usable(folder):
    """Why `folder` cannot be used (creating it if missing), or None."""
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        if not folder.is_dir():
            return "it is not a folder"
    except OSError as error:
        return f"it cannot be created ({type(error).__name__}: {error})"
    for place in (folder, folder / '__pycache__'):    # numba's files
        if place.is_dir():
            why = _problem(place)
            if why is not None:
                return why if place == folder else f"its __pycache__: {why}"
    if not os.access(folder, os.W_OK | os.X_OK):
        return "it cannot be written"
    return None


def cache_folder(warn=True):
    """The private folder where generated modules (and numba's cache of
    them) are kept, or None where none can be used.

    ``INTERLACED_CACHE`` if set, else ``~/.cache/interlaced``, else (where
    that cannot be created) ``interlaced-cache-<uid>`` in the system's
    temporary folder.  A folder that another user owns, that others may
    write to, that holds another user's files, or that cannot be written
    is not used: one warning per process names it (unless `warn` is
    False).
    """
    folder, given = _folder()
    why = _usable(folder)
    if why is not None and not given and not folder.is_dir():
        folder = _fallback()        # no home folder to write in
        why = _usable(folder)
    if why is None:
        return folder
    if warn:
        _warn_once(folder, why)
    return None


def _lock_for(name):
    with _guard:
        return _locks.setdefault(name, threading.Lock())


@contextmanager
def file_lock(path):
    """An exclusive OS lock on the file `path` (created), while in use.

    ``fcntl.flock`` on POSIX, ``msvcrt.locking`` on Windows; the lock goes
    with the process if it dies.
    """
    with open(path, 'a+b') as file:
        try:
            import fcntl
        except ImportError:                      # Windows
            import msvcrt
            file.seek(0)
            while True:
                try:
                    msvcrt.locking(file.fileno(), msvcrt.LK_LOCK, 1)
                    break
                except OSError:     # LK_LOCK gives up after 10 s: again
                    continue
            try:
                yield
            finally:
                file.seek(0)
                msvcrt.locking(file.fileno(), msvcrt.LK_UNLCK, 1)
            return
        fcntl.flock(file.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(file.fileno(), fcntl.LOCK_UN)


def _remove_leftovers(folder, name):
    """Temporary files of `name` (its lock is held) and stale ones."""
    now = time.time()
    for path in folder.glob(f"{PREFIX}*.tmp"):
        try:
            if path.name.startswith(name + '.') or \
                    now - path.stat().st_mtime > _STALE:
                path.unlink()
        except OSError:
            pass                                 # gone, or not ours


def _write(path, data):
    """`data` into `path` atomically: a temporary file, then a rename."""
    handle, temporary = tempfile.mkstemp(dir=path.parent,
                                         prefix=path.stem + '.',
                                         suffix='.tmp')
    try:
        with os.fdopen(handle, 'wb') as file:
            file.write(data)
        os.replace(temporary, path)
    except BaseException:
        pathlib.Path(temporary).unlink(missing_ok=True)
        raise


def _run(name, text, filename, injected):
    """A new module `name` with `text` run in it.

    It is in `sys.modules` while it runs, for numba (its cache finds a
    compiled function's globals by importing its module by name) and
    stays there only if it ran: `module_for` gives modules from `_done`
    alone, so no other thread sees one half made.
    """
    module = type(sys)(name)
    module.__file__ = filename
    module.__dict__.update(injected)
    sys.modules[name] = module
    try:
        exec(compile(text, filename, 'exec'), module.__dict__)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def _cached(plan, name, folder):
    """The module from (or written anew into) the cache `folder`, or None
    where the folder fails us (warned)."""
    path = folder / f"{name}.py"
    text = codegen.source(plan)
    data = text.encode()
    with ExitStack() as held:
        try:
            held.enter_context(file_lock(folder / f"{name}.lock"))
            _remove_leftovers(folder, name)
            try:
                same = path.read_bytes() == data
            except FileNotFoundError:
                same = False
            if not same:
                _write(path, data)
        except OSError as error:         # a full disk, a read-only one
            _warn_once(folder, f"it cannot be written "
                       f"({type(error).__name__}: {error})")
            return None
        # The text itself runs; the file is where numba's cache of it
        # lives (its index follows the file's time stamp).
        return _run(name, text, str(path), {})


def module_for(plan):
    """The generated module of a plan, compiled (or loaded) by numba.

    Kernels importable by name are imported by the module, cached in the
    cache folder; other kernels (closures, a notebook's), or any kernel
    where no cache folder can be used, are put in the module's namespace
    and compiled without numba's cache.

    Raises
    ------
    KernelCompileError
        Where numba refuses the module, naming the block and kernel at
        fault (`failures.named`); once per process for each structure.
    """
    name = f"{PREFIX}{plan.digest}"
    found = _done.get(name)
    if found is not None:
        return found
    with _lock_for(name):
        found = _done.get(name)
        if found is not None:
            return found
        if name in _failed:
            raise _failed[name].with_traceback(None)
        kernels.register()
        folder = None
        if all(codegen.importable(f) for _, f in plan.kernels):
            folder = cache_folder()
        try:
            module = None if folder is None else _cached(plan, name, folder)
            if module is None:
                module = _run(name, codegen.source(plan, injected=True),
                              f"<{name}>",
                              {f"_{k}": f for k, f in plan.kernels})
        except Exception as error:
            # numba raises its NumbaError family, but NotImplementedError
            # (and others) from its lowering: whatever it raised, the
            # kernels are checked alone (`failures.named`).
            from systems.simulation.compiled.failures import named
            failure = named(plan, error)
            if failure is None:
                raise
            _failed[name] = failure
            raise failure from None
        _done[name] = module
        return module


def empty_folder():
    """Remove every generated module and numba's cache of them.

    Only files this toolbox made (named ``interlaced_loop_*``) are
    removed from the cache folder and its ``__pycache__``; modules already
    loaded in this process stay loaded.

    Returns
    -------
    int
        The number of files removed.
    """
    folder, given = _folder()
    places = [folder, _fallback()] if not given else [folder]
    removed = 0
    for place in places:
        for where in (place, place / '__pycache__'):
            if not where.is_dir():
                continue
            for path in where.glob(f"{PREFIX}*"):
                try:
                    path.unlink()          # a link itself, never its target
                    removed += 1
                except (IsADirectoryError, PermissionError):
                    pass
                except FileNotFoundError:
                    pass
    return removed
