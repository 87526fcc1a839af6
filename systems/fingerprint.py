"""Record keys: a hash of everything that determines a run's record.

A sweep's store holds one record per key; a resume reuses a record only
where the key is the same, so the key covers everything the record
depends on (`run_keys`):

* the loop: every block's class, name, signals, parameter values and
  declaration (its ``construction`` arguments, such as the angle
  sensor's seed and bandwidth, included), its equations, and the loop's
  connection, input and output maps.  A `blocks.Block` with a kernel
  gives its kernel's functions (their source and code) and the source of
  every `blocks.jitable` helper; a linear block its matrices; any other
  python-control block its update and output functions' code: bytecode,
  constants, names, default values, closure cell values, the functions
  and constants (numbers, strings, tuples, arrays) among the module-level
  names it reads, and the source of its module;
* the run: time points, set-point, initial state (the initial estimates
  included), every option of `simulate` (solver, tolerances, step budget,
  state bounds), and which simulation path runs it (`tasks.simulation_path`);
* the measure: its qualified name, its code and the source of its module
  (and, for a callable object, its attributes);
* the toolbox's own source (``blocks/*.py``, ``systems/**/*.py``: its
  version number stays fixed while the source changes), the versions of
  Python, python-control, numpy and scipy.

Module-level lists, dicts and other mutable objects that a function reads
are left out (they are caches and counters more often than settings): a
value that decides a result belongs in a block's ``params`` or
``construction``.  A closure cell, parameter or attribute holding an
object that none of the rules above describes (no ``__dict__``, not a
number, array, container, function or class) cannot be part of a key:
`FingerprintError` says which, and a sweep without a store still runs.
"""

import functools
import hashlib
import importlib.metadata
import inspect
import json
import sys
import types
from pathlib import Path

import control as ct
import numpy as np
import scipy

import blocks

__all__ = ['FingerprintError', 'canonical', 'digest', 'loop_fingerprint',
           'toolbox_source_hash', 'toolbox_version', 'run_keys']


class FingerprintError(TypeError):
    """A value that cannot be part of a record's key (see the module notes).

    The message names where the value sits; a sweep of it runs without a
    store (``store=None``).
    """


def digest(data):
    """The SHA-256 hex digest of a canonical structure (or bytes)."""
    if not isinstance(data, bytes):
        data = json.dumps(data, separators=(',', ':')).encode()
    return hashlib.sha256(data).hexdigest()


@functools.cache
def _file_digest(path, mtime_ns, size):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _module_source(module_name):
    """Digest of a module's source file, or None (built in, a notebook)."""
    module = sys.modules.get(module_name)
    path = getattr(module, '__file__', None)
    if not path or not path.endswith('.py'):
        return None
    try:
        stat = Path(path).stat()
    except OSError:
        return None
    return _file_digest(path, stat.st_mtime_ns, stat.st_size)


def _number(value):
    value = float(value)
    return ['f', value.hex()]


def _array(value, where):
    array = np.asarray(value)
    if array.dtype == object:
        return ['seq', [canonical(item, f'{where}[{k}]')
                        for k, item in enumerate(array.ravel())],
                list(array.shape)]
    if array.dtype.kind in 'biuf':
        array = array.astype(bool if array.dtype.kind == 'b' else float)
    elif array.dtype.kind == 'c':
        array = array.astype(complex)
    else:
        raise FingerprintError(f"{where}: an array of dtype {array.dtype} "
                               "cannot be part of a record's key")
    data = np.ascontiguousarray(array).tobytes()
    return ['a', array.dtype.str, list(array.shape),
            hashlib.sha256(data).hexdigest()]


def _class(cls):
    return ['class', cls.__module__, cls.__qualname__,
            _module_source(cls.__module__)]


def _code(code):
    consts = [_code(c) if isinstance(c, types.CodeType)
              else canonical(c, f'constant of {code.co_name}')
              for c in code.co_consts]
    return ['code', code.co_name, hashlib.sha256(code.co_code).hexdigest(),
            consts, list(code.co_names), list(code.co_varnames),
            list(code.co_freevars), code.co_argcount,
            code.co_kwonlyargcount, code.co_flags]


def _read_names(code):
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _read_names(const)
    return names


_CONSTANTS = (type(None), bool, int, float, complex, str, bytes,
              np.generic, np.ndarray, tuple, frozenset)


def _global(value, where, seen):
    """A module-level name a function reads (mutable objects left out)."""
    if isinstance(value, types.FunctionType | types.ModuleType | type
                  | types.BuiltinFunctionType | np.ufunc):
        return canonical(value, where, seen)
    if isinstance(value, _CONSTANTS):
        try:
            return canonical(value, where, seen)
        except FingerprintError:
            pass
    return ['mutable', type(value).__qualname__]


def _function(fn, where, seen):
    where = f"{where} ({fn.__module__}.{fn.__qualname__})"
    cells = []
    for k, cell in enumerate(fn.__closure__ or ()):
        try:
            contents = cell.cell_contents
        except ValueError:              # a cell not yet filled
            cells.append(['empty'])
            continue
        name = fn.__code__.co_freevars[k]
        cells.append(canonical(contents, f"{where}: closure cell {name!r}",
                               seen))
    names = sorted(_read_names(fn.__code__) & set(fn.__globals__))
    return ['function', fn.__module__, fn.__qualname__, _code(fn.__code__),
            canonical(fn.__defaults__, f'{where}: defaults', seen),
            canonical(fn.__kwdefaults__, f'{where}: defaults', seen), cells,
            [[name, _global(fn.__globals__[name], f'{where}: {name}', seen)]
             for name in names],
            _module_source(fn.__module__)]


def _source(fn):
    try:
        return inspect.getsource(fn)
    except (OSError, TypeError):
        return None


def _kernel(kernel, where, seen):
    functions = {role: [_source(fn), canonical(fn, f'{where} {role}', seen)]
                 for role, fn in sorted(kernel.functions.items())}
    expansions = {name: [list(e.names), canonical(e.expand, where, seen)]
                  for name, e in sorted(kernel.expansions.items())}
    return ['kernel', list(kernel.params), bool(kernel.feedthrough),
            functions, expansions, _jitable_sources()]


def _jitable_sources():
    helpers = sorted(blocks.kernel.JITABLE,
                     key=lambda fn: (fn.__module__, fn.__qualname__))
    return [[fn.__module__, fn.__qualname__, _source(fn)] for fn in helpers]


def _declaration(declared, where, seen):
    return {
        'declared': declared.declared,
        'feedthrough': _array(declared.feedthrough, where),
        'rules': {name: canonical(rule, f'{where} rule {name!r}', seen)
                  for name, rule in sorted(declared.rules.items())},
        'state_bounds': canonical(dict(declared.state_bounds), where, seen),
        'shared': sorted(declared.shared),
        'construction': canonical(dict(declared.construction), where, seen),
        'kernel': (None if declared.kernel is None
                   else _kernel(declared.kernel, where, seen)),
        'kernel_params': list(declared.kernel_params),
        'causes': list(declared.causes)}


def _system(sys_, seen):
    """A python-control system: its signals, parameters and equations."""
    where = f"block '{sys_.name}'"
    parts = {'class': _class(type(sys_)), 'name': sys_.name,
             'inputs': list(sys_.input_labels),
             'outputs': list(sys_.output_labels),
             'states': list(sys_.state_labels),
             'dt': canonical(sys_.dt, where),
             'params': canonical(dict(sys_.params), f'{where} params', seen)}
    if isinstance(sys_, ct.InterconnectedSystem):
        parts['maps'] = [_array(m, where) for m in (
            sys_.connect_map, sys_.input_map, sys_.output_map)]
        parts['blocks'] = [_system(s, seen) for s in sys_.syslist]
        return parts
    declared = blocks.declaration(sys_)
    parts['declaration'] = _declaration(declared, where, seen)
    if isinstance(sys_, ct.StateSpace):
        parts['matrices'] = [_array(m, where)
                             for m in (sys_.A, sys_.B, sys_.C, sys_.D)]
    elif declared.kernel is None:        # a kernel Block's functions wrap it
        parts['functions'] = [
            canonical(fn, f'{where} {role}', seen) for role, fn in
            (('update', sys_.updfcn), ('output', sys_.outfcn))]
    return parts


def canonical(value, where='value', seen=None):
    """A JSON structure that is equal for values that run alike.

    Numbers compare by value (``30`` and ``30.0`` alike, floats exactly),
    numeric sequences and arrays by their float64 entries and shape,
    mappings by sorted items; functions, classes and python-control
    systems as described in the module notes.

    Raises
    ------
    FingerprintError
        For a value none of the rules describes; the message says where
        it is (`where`).
    """
    seen = set() if seen is None else seen
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int | float | np.integer | np.floating):
        if isinstance(value, int | np.integer) and abs(int(value)) > 2**53:
            return ['i', str(int(value))]
        return _number(value)
    if isinstance(value, complex | np.complexfloating):
        return ['c', float(value.real).hex(), float(value.imag).hex()]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, bytes):
        return ['b', hashlib.sha256(value).hexdigest()]
    if isinstance(value, np.ndarray):
        return _array(value, where)
    if isinstance(value, types.ModuleType):
        return ['module', value.__name__]
    if isinstance(value, type):
        return _class(value)
    if isinstance(value, types.BuiltinFunctionType | np.ufunc):
        return ['builtin', getattr(value, '__module__', None),
                getattr(value, '__qualname__', value.__name__)]
    if id(value) in seen:                 # a cycle: named, not repeated
        return ['cycle', type(value).__qualname__]
    seen = seen | {id(value)}
    if isinstance(value, list | tuple):
        try:
            return _array(np.asarray(value, dtype=float), where)
        except (TypeError, ValueError):
            return ['seq', [canonical(item, f'{where}[{k}]', seen)
                            for k, item in enumerate(value)]]
    if isinstance(value, dict):
        return ['d', sorted(
            ([canonical(k, where, seen),
              canonical(item, f'{where}[{k!r}]', seen)]
             for k, item in value.items()), key=json.dumps)]
    if isinstance(value, set | frozenset):
        return ['set', sorted((canonical(item, where, seen)
                               for item in value), key=json.dumps)]
    if isinstance(value, types.FunctionType):
        return _function(value, where, seen)
    if isinstance(value, types.MethodType):
        return ['method', canonical(value.__func__, where, seen),
                canonical(value.__self__, where, seen)]
    if isinstance(value, functools.partial):
        return ['partial', canonical(value.func, where, seen),
                canonical(value.args, where, seen),
                canonical(value.keywords, where, seen)]
    if isinstance(value, ct.InputOutputSystem):
        return _system(value, seen)
    state = getattr(value, '__dict__', None)
    if isinstance(state, dict):
        return ['object', _class(type(value)),
                canonical(dict(state), f'{where} attributes', seen)]
    raise FingerprintError(
        f"{where}: a {type(value).__module__}.{type(value).__qualname__} "
        "cannot be part of a record's key (not a number, array, container, "
        "function, class or object with attributes); a sweep with this "
        "value cannot use a store: give the value as a block parameter or "
        "construction argument, or sweep without a store")


def loop_fingerprint(loop):
    """The digest of a loop's blocks, equations and connections."""
    return digest(_system(loop, set()))


@functools.cache
def toolbox_source_hash():
    """Digest of the toolbox's source: ``blocks/*.py``, ``systems/**/*.py``.

    Computed once per process.
    """
    roots = [Path(blocks.__file__).parent,
             Path(sys.modules['systems'].__file__).parent]
    files = sorted(path for root in roots for path in
                   (root.glob('*.py') if root.name == 'blocks'
                    else root.rglob('*.py')))
    sha = hashlib.sha256()
    for path in files:
        sha.update(f"{path.parent.name}/{path.name}\0".encode())
        sha.update(path.read_bytes())
    return sha.hexdigest()


@functools.cache
def toolbox_version():
    """The installed toolbox's version (metadata only: never in a key)."""
    return _installed('interlaced')


def _installed(name):
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def _environment():
    """What besides the toolbox's source computes a record: the versions
    of Python and of the packages the paths run on (numba compiles the
    compiled path, scikit-sundae ships its CVODE)."""
    return {'python': list(sys.version_info[:2]), 'control': ct.__version__,
            'numpy': np.__version__, 'scipy': scipy.__version__,
            'numba': _installed('numba'),
            'scikit-sundae': _installed('scikit-sundae'),
            'toolbox': toolbox_source_hash()}


def run_keys(loop_digest, settings, variants):
    """The record key of each variant of one loop of a sweep.

    Parameters
    ----------
    loop_digest : str
        `loop_fingerprint` of the loop (computed once per sweep).
    settings : dict
        What the runs share besides the loop: time points, set-point,
        initial state, `simulate`'s options, the simulation path and the
        measure (any values `canonical` takes).
    variants : sequence of dict
        Parameter overrides of each run.

    Returns
    -------
    list of str
        Hex digests, one per variant.
    """
    prefix = digest([loop_digest, canonical(settings, 'sweep setting'),
                     _environment()])
    return [hashlib.sha256(f"{prefix}|{_variant_text(v)}".encode())
            .hexdigest() for v in variants]


def _variant_text(params):
    """A variant's overrides as canonical text (floats fast, as `canonical`
    numbers; anything else through `canonical`): a sweep of 10,000
    variants keys them in tens of milliseconds."""
    parts = []
    for name in sorted(params):
        value = params[name]
        if isinstance(value, float | np.floating):
            text = float(value).hex()
        elif isinstance(value, int | np.integer) and not isinstance(
                value, bool) and abs(int(value)) <= 2**53:
            text = float(value).hex()
        else:
            text = json.dumps(canonical(value, f'variant {name!r}'))
        parts.append(f"{json.dumps(name)}:{text}")
    return ','.join(parts)
