"""Record keys: a hash of everything that determines a run's record.

A sweep's store holds one record per key; a resume reuses a record only
where the key is the same, so the key covers everything the record
depends on (`run_keys`):

* the loop: every block's class, name, signals, parameter values and
  declaration (its ``construction`` arguments, such as the angle
  sensor's seed and bandwidth, included), its equations, and the loop's
  connection, input and output maps.  A `blocks.Block` with a kernel
  gives its kernel's functions, a linear block its matrices, any other
  python-control block its update and output functions, each by its
  identity (`blocks.identity`: code, closure, defaults and the globals
  it reads, followed through the user's own modules);
* the run: time points, set-point, initial state (the initial estimates
  included), every option of `simulate` (solver, tolerances, step budget,
  state bounds), and which route runs it, path and solver
  (`tasks.simulation_route`);
* the measure: its qualified name, its identity by the same rules (a
  callable object by its class, whose methods are followed, and its
  attributes; a bound method by its function and instance; a
  ``functools.partial`` by its function and arguments) and the version
  the sweep declares for it (``measure_version``);
* the toolbox's own source (``blocks/*.py``, ``systems/**/*.py``: its
  version number stays fixed while the source changes), the versions of
  Python, python-control, numpy and scipy.

Nothing else: a key is a function of what computes the run, the same in
a fresh process and before and after any sweep on any executor (a class
counts by its methods and attributes, not by what pickling caches on it,
`blocks.identity`), so that the same sweep called again computes nothing.

Values compare as data here (``30`` and ``30.0`` alike, lists as
arrays), mappings by sorted items, objects by their class and
attributes.  Module-level lists, dicts, sets and instances of installed
packages' classes that a function reads are named by their type only
(they are caches, counters and loggers more often than settings; an
instance of a class of the user's, or a ``types.SimpleNamespace``, is
followed): a value that decides a
result belongs in a block's ``params`` or ``construction``, or in a
constant (number, string, tuple, array), or the measure's declared
version.  A closure cell, parameter or attribute holding an object that
none of the rules describes (no ``__dict__``, not a number, array,
container, function or class) cannot be part of a key:
`FingerprintError` says which, and a sweep without a store still runs.
"""

import functools
import hashlib
import importlib.metadata
import json
import sys
import types
from pathlib import Path

import control as ct
import numpy as np
import scipy

import blocks
import blocks.identity
from systems.errors import FingerprintError

__all__ = ['FingerprintError', 'canonical', 'digest', 'loop_fingerprint',
           'toolbox_source_hash', 'toolbox_version', 'run_keys']



def digest(data):
    """The SHA-256 hex digest of a canonical structure (or bytes)."""
    if not isinstance(data, bytes):
        data = json.dumps(data, separators=(',', ':')).encode()
    return hashlib.sha256(data).hexdigest()


def _number(value):
    value = float(value)
    return ['f', value.hex()]


def _array(value, where):
    array = np.asarray(value)
    if array.dtype == object:
        return ['seq', [canonical(item, f'{where}[{k}]')
                        for k, item in enumerate(array.ravel().tolist())],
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


def _other(walk, value, where, read):
    """What `blocks.identity` leaves to a record's rules (module notes)."""
    mutable = ['mutable', type(value).__module__, type(value).__qualname__]
    if not read:
        return canonical(value, where, walk)
    if isinstance(value, ct.InputOutputSystem | types.SimpleNamespace) or (
            hasattr(value, '__dict__')
            and blocks.identity.is_user_class(type(value))):
        try:
            return canonical(value, where, walk)
        except FingerprintError:
            return mutable
    return mutable


def _walk():
    return blocks.identity.Walk(other=_other)


def _kernel(kernel, where, walk):
    functions = {role: walk.function(fn, f'{where} kernel {role}')
                 for role, fn in sorted(kernel.functions.items())}
    expansions = {name: [list(e.names), canonical(e.expand, where, walk)]
                  for name, e in sorted(kernel.expansions.items())}
    return ['kernel', list(kernel.params), bool(kernel.feedthrough),
            functions, expansions]


def _declaration(declared, where, walk):
    return {
        'declared': declared.declared,
        'feedthrough': _array(declared.feedthrough, where),
        'rules': {name: canonical(rule, f'{where} rule {name!r}', walk)
                  for name, rule in sorted(declared.rules.items())},
        'state_bounds': canonical(dict(declared.state_bounds), where, walk),
        'shared': sorted(declared.shared),
        'construction': canonical(dict(declared.construction), where, walk),
        'kernel': (None if declared.kernel is None
                   else _kernel(declared.kernel, where, walk)),
        'kernel_params': list(declared.kernel_params),
        'causes': list(declared.causes),
        'sampling': canonical(declared.sampling, where, walk),
        'law': canonical(declared.law, f'{where} law', walk)}


def _system(sys_, walk):
    """A python-control system: its signals, parameters and equations."""
    where = f"block '{sys_.name}'"
    parts = {'class': walk.value(type(sys_), where), 'name': sys_.name,
             'inputs': list(sys_.input_labels),
             'outputs': list(sys_.output_labels),
             'states': list(sys_.state_labels),
             'dt': canonical(sys_.dt, where, walk),
             'params': canonical(dict(sys_.params), f'{where} params', walk)}
    if isinstance(sys_, ct.InterconnectedSystem):
        parts['maps'] = [_array(m, where) for m in (
            sys_.connect_map, sys_.input_map, sys_.output_map)]
        parts['blocks'] = [_system(s, walk) for s in sys_.syslist]
        return parts
    declared = blocks.declaration(sys_)
    parts['declaration'] = _declaration(declared, where, walk)
    if isinstance(sys_, ct.StateSpace):
        parts['matrices'] = [_array(m, where)
                             for m in (sys_.A, sys_.B, sys_.C, sys_.D)]
    elif declared.kernel is None:        # a kernel Block's functions wrap it
        parts['functions'] = [
            canonical(fn, f'{where} {role}', walk) for role, fn in
            (('update', sys_.updfcn), ('output', sys_.outfcn))]
    return parts


_CODE_KINDS = (types.FunctionType, types.MethodType, functools.partial,
               types.ModuleType, type, types.BuiltinFunctionType, np.ufunc,
               staticmethod, classmethod, property)


def canonical(value, where='value', walk=None):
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
    walk = _walk() if walk is None else walk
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
    if isinstance(value, _CODE_KINDS) or isinstance(
            getattr(value, 'py_func', None), types.FunctionType):
        return walk.value(value, where)
    if isinstance(value, ct.InputOutputSystem):
        return _system(value, walk)
    if id(value) in walk.visiting:        # a cycle: named, not repeated
        return ['cycle', type(value).__qualname__]
    walk.visiting.add(id(value))
    try:
        return _container(value, where, walk)
    finally:
        walk.visiting.discard(id(value))


def _container(value, where, walk):
    if isinstance(value, list | tuple):
        try:
            return _array(np.asarray(value, dtype=float), where)
        except (TypeError, ValueError):
            return ['seq', [canonical(item, f'{where}[{k}]', walk)
                            for k, item in enumerate(value)]]
    if isinstance(value, dict):
        return ['d', sorted(
            ([canonical(k, where, walk),
              canonical(item, f'{where}[{k!r}]', walk)]
             for k, item in value.items()), key=json.dumps)]
    if isinstance(value, set | frozenset):
        return ['set', sorted((canonical(item, where, walk)
                               for item in value), key=json.dumps)]
    state = getattr(value, '__dict__', None)
    if isinstance(state, dict):
        return ['object', walk.value(type(value), where),
                canonical(dict(state), f'{where} attributes', walk)]
    raise FingerprintError(
        f"{where}: a {type(value).__module__}.{type(value).__qualname__} "
        "cannot be part of a record's key (not a number, array, container, "
        "function, class or object with attributes); a sweep with this "
        "value cannot use a store: give the value as a block parameter or "
        "construction argument, or sweep without a store")


def loop_fingerprint(loop):
    """The digest of a loop's blocks, equations and connections."""
    return digest(_system(loop, _walk()))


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


def toolbox_version():
    """The installed toolbox's version, `systems.__version__` (metadata
    only: never in a key)."""
    return sys.modules['systems'].__version__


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
