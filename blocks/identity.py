"""A function's identity: everything that decides what it computes.

Compiled code freezes what a kernel reads, and a stored record stands for
what its measure computed; both are named by this identity (the compiled
path's module by its kernels', `systems.fingerprint` a record's key by
its measure's).  The identity of a function is

* its code: bytecode, constants (nested functions' code included), names,
  argument layout, default values;
* the values of its closure cells and of the globals it reads (its names
  resolved in its module; the builtins are the interpreter's, named by
  Python's version), by the value rules below, and the modules it
  imports inside its body;
* every function it reaches so, followed to what that one reads (a cycle
  named, not repeated); a `blocks.kernel` primitive with its scalar form.

Values: numbers (by type and exact value), strings, bytes, None, numpy
arrays and scalars (dtype, shape, bytes), tuples and frozensets of these;
functions as above (a numba dispatcher as its Python function), bound
methods (function and instance), ``functools.partial`` (function,
arguments); classes and modules by where they live (`is_user_module`): a
user's module (the toolbox's own included: anything outside the standard
library and the installed packages) is followed to the attributes that
the code reads from it (its names found on the module), a user's class
to its methods and class attributes (not its layout, names and what the
interpreter caches there: pickle's ``__slotnames__``, written when an
instance is first pickled, changed every loop's record key after a
process-pool sweep); an installed module, class or
function is named with its distribution's version.

Anything else (a list, a dict, an instance) cannot be hashed faithfully:
its contents change without its name changing.  `Walk` (strict) refuses
it with `KernelIdentityError`; `systems.fingerprint` gives a walk its own
rules for such values (`Walk.other`).
"""

import functools
import hashlib
import itertools
import json
import operator
import sys
import types
import weakref

import numpy as np

from .bytecode import code_of as _code
from .bytecode import constant as _constant
from .bytecode import text_digest as _sha
from .provenance import is_user_module, module_version

__all__ = ['KernelIdentityError', 'Walk', 'function_identity',
           'kernel_identity', 'check_kernel', 'is_user_module',
           'is_user_class', 'digest']


class KernelIdentityError(TypeError):
    """A kernel reads a value that cannot be part of its compiled identity.

    The message names the kernel function, the variable and the way out
    (make it a parameter of the block).
    """


_SCALARS = (type(None), bool, int, float, complex, str, bytes)
_IMMUTABLE = (*_SCALARS, types.BuiltinFunctionType, np.ufunc)


#: id of a function -> (weak reference, what `Walk._remembered` checks).
_REMEMBERED = {}
_MISSING = object()


def _remember(fn, entry):
    key = id(fn)
    _REMEMBERED[key] = (weakref.ref(
        fn, lambda _, key=key: _REMEMBERED.pop(key, None)), entry)


def _reads(fn):
    """The objects a function reads, in a fixed order (None for a cell
    not yet filled)."""
    code = _code(fn.__code__)
    reads = [fn.__code__, fn.__defaults__, fn.__kwdefaults__]
    try:
        reads += [cell.cell_contents for cell in fn.__closure__ or ()]
    except ValueError:
        return None
    namespace = fn.__globals__
    reads += map(namespace.get, code.sorted_names, itertools.repeat(_MISSING))
    reads += [sys.modules.get(name) for name in code.imports]
    return reads


def _immutable(reads):
    """The functions among `reads` if all the others are immutable (the
    function's token may then be remembered), else None."""
    if reads is None or reads[2] is not None:
        return None
    functions = []
    for item in reads[1:]:
        if isinstance(item, types.FunctionType):
            functions.append(item)
        elif isinstance(item, types.ModuleType):
            if is_user_module(item):
                return None
        elif not (item is _MISSING or isinstance(item, _IMMUTABLE) or (
                isinstance(item, tuple) and all(
                    isinstance(x, _SCALARS) for x in item))):
            return None
    return functions


def _primitives():
    kernel = sys.modules.get('blocks.kernel')
    return {} if kernel is None else kernel.PRIMITIVES


class Walk:
    """One identity computation: values to JSON structures, functions to
    digests (each function once per walk).

    Parameters
    ----------
    other : callable, optional
        ``other(walk, value, where, read)``: the structure of a value that
        the rules of the module notes do not describe, `read` telling a
        module-level value that a function reads by name (or an item of
        one); by default (a strict walk, a kernel's)
        `KernelIdentityError`.
    """

    def __init__(self, other=None):
        self.other = other
        self.visiting = set()         # containers `other` is inside
        self._functions = {}
        self._alive = []              # ids stay unique while walking

    def value(self, value, where, names=frozenset(), read=False):
        """The structure of a value; `names` are what its reader reads
        (the attributes followed on a user's module), `read` whether it
        is a module-level value read by name."""
        if value is None or isinstance(value, bool | str):
            return value
        if isinstance(value, _SCALARS):
            return _constant(value)
        if isinstance(value, np.ndarray):
            return self._array(value, where)
        if isinstance(value, np.generic):
            return ['np', value.dtype.str, self._array(np.asarray(value),
                                                       where)]
        if isinstance(value, tuple):
            return ['t', [self.value(item, f'{where}[{k}]', names, read)
                          for k, item in enumerate(value)]]
        if isinstance(value, frozenset):
            return ['fs', sorted((self.value(item, where, names, read)
                                  for item in value), key=json.dumps)]
        if isinstance(value, types.FunctionType):
            return self.function(value, where)
        if isinstance(value, types.ModuleType):
            return self.module(value, names, where)
        if isinstance(value, type):
            return self.cls(value, where)
        if isinstance(value, types.BuiltinFunctionType | np.ufunc):
            module = getattr(value, '__module__', None)
            return ['builtin', module, getattr(value, '__qualname__',
                                               value.__name__)]
        if isinstance(value, types.MethodType):
            return ['method', self.value(value.__func__, where),
                    self.value(value.__self__, f'{where}.__self__', names)]
        if isinstance(value, functools.partial):
            return ['partial', self.value(value.func, where),
                    self.value(value.args, f'{where} arguments', names),
                    self.value(tuple(sorted(value.keywords.items())),
                               f'{where} keywords', names)]
        if isinstance(value, staticmethod | classmethod):
            return [type(value).__name__, self.value(value.__func__, where)]
        if isinstance(value, property):
            return ['property', [self.value(f, where) for f in (
                value.fget, value.fset, value.fdel)]]
        python = getattr(value, 'py_func', None)  # a numba dispatcher
        if isinstance(python, types.FunctionType):
            return ['dispatcher', self.function(python, where)]
        if self.other is not None:
            return self.other(self, value, where, read)
        raise KernelIdentityError(
            f"{where} is a {type(value).__module__}."
            f"{type(value).__qualname__}, which cannot be part of the "
            "kernel's compiled identity (its contents can change unseen, "
            "and compiled code would keep the old ones): make it a "
            "parameter of the block (blocks.Kernel(params=...)), or a "
            "number, tuple or array")

    def reached(self, fn):
        """The token of `fn` if this walk reached it, else None."""
        return self._functions.get(id(fn)) if any(
            f is fn for f in self._alive) else None

    def _array(self, array, where):
        if array.dtype == object:
            return ['ao', list(array.shape),
                    [self.value(item, f'{where}[{k}]')
                     for k, item in enumerate(array.ravel().tolist())]]
        data = np.ascontiguousarray(array).tobytes()
        return ['a', array.dtype.str, list(array.shape),
                hashlib.sha256(data).hexdigest()]

    def function(self, fn, where):
        """A function's identity (see the module notes) as a token."""
        key = id(fn)
        found = self._functions.get(key)
        if found is not None:
            return found
        module = fn.__module__
        self._functions[key] = ['cycle', module, fn.__qualname__]
        self._alive.append(fn)
        try:
            token = self._token(fn, where)
        except BaseException:         # no cycle marker left for a retry
            del self._functions[key]
            raise
        self._functions[key] = token
        return token

    def _token(self, fn, where):
        module = fn.__module__
        reads = None if self.other is not None else _reads(fn)
        token = self._remembered(fn, reads, where)
        if token is None:
            home = sys.modules.get(module) if module else None
            if home is not None and not is_user_module(home) and \
                    getattr(home, '__dict__', None) is fn.__globals__:
                token = ['installed', module, fn.__qualname__,
                         module_version(module)]
            else:
                token = ['function', module, fn.__qualname__,
                         _sha(json.dumps(self._parts(fn, where)))]
            functions = _immutable(reads)
            if functions is not None:
                _remember(fn, (reads, functions, [
                    self._functions.get(id(f)) for f in functions], token))
        return token

    # A strict walk's token of a function stands while the objects that
    # the function reads are the same objects, each immutable (a number,
    # a string, a function whose own token stands, an installed module):
    # re-reading them is all a kernel's check costs per simulation.

    def _remembered(self, fn, reads, where):
        found = _REMEMBERED.get(id(fn))
        if reads is None or found is None or found[0]() is not fn:
            return None
        _, (before, functions, nested, token) = found
        if len(before) != len(reads) or not all(map(operator.is_, before,
                                                    reads)):
            return None
        for function, known in zip(functions, nested, strict=True):
            if self.function(function, where) != known:
                return None
        return token

    def _parts(self, fn, where):
        where = f"{where} ({fn.__module__}.{fn.__qualname__})"
        code = _code(fn.__code__)
        names = code.names
        cells = []
        for name, cell in zip(fn.__code__.co_freevars, fn.__closure__ or (),
                              strict=True):
            try:
                contents = cell.cell_contents
            except ValueError:              # a cell not yet filled
                cells.append(['empty'])
                continue
            cells.append(self.value(contents, f"{where}: closure cell "
                                    f"{name!r}", names))
        namespace = fn.__globals__
        reads = []
        for name in code.sorted_names:
            if name in namespace:
                reads.append([name, self.value(
                    namespace[name], f'{where}: global {name!r}', names,
                    read=True)])
        imported = [[name, self.module(sys.modules[name], names, where)]
                    for name in code.imports if name in sys.modules]
        parts = [code.digest,
                 self.value(fn.__defaults__, f'{where}: defaults'),
                 self.value(tuple(sorted((fn.__kwdefaults__ or {}).items())),
                            f'{where}: defaults'), cells, reads, imported]
        scalar = _primitives().get(fn)
        if scalar is not None:
            parts.append(self.function(scalar, where))
        return parts

    def module(self, module, names, where):
        """A module: a user's followed to the attributes in `names`."""
        name = module.__name__
        if not is_user_module(module):
            return ['module', name, module_version(name)]
        key = ('module', id(module), names)
        found = self._functions.get(key)
        if found is not None:
            return found
        self._functions[key] = ['cycle', name]
        namespace = vars(module)
        try:
            token = ['module', name, [
                [attr, self.value(namespace[attr],
                                  f"{where}: {name}.{attr}", names,
                                  read=True)]
                for attr in sorted(names) if attr in namespace]]
        except BaseException:
            del self._functions[key]
            raise
        self._functions[key] = token
        return token

    def cls(self, cls, where):
        """A class: a user's by its bases, methods and class attributes."""
        if not is_user_class(cls):
            return ['class', cls.__module__, cls.__qualname__,
                    module_version(cls.__module__)]
        key = id(cls)
        found = self._functions.get(key)
        if found is not None:
            return found
        self._functions[key] = ['cycle', cls.__module__, cls.__qualname__]
        self._alive.append(cls)
        where = f"{where} (class {cls.__module__}.{cls.__qualname__})"
        try:
            attributes = [[name, self.value(item, f'{where}.{name}',
                                            read=True)]
                          for name, item in sorted(vars(cls).items())
                          if name not in _CLASS_INTERNALS]
            token = ['class', cls.__module__, cls.__qualname__,
                     [self.cls(base, where) for base in cls.__bases__],
                     _sha(json.dumps(attributes))]
        except BaseException:
            del self._functions[key]
            raise
        self._functions[key] = token
        return token


#: ``Py_TPFLAGS_HEAPTYPE``: a class defined by a class statement (not C).
_HEAP_TYPE = 1 << 9

#: A class's entries that compute nothing: its layout and names, and what
#: the interpreter writes there as it goes.  Pickling an instance the
#: first time (cloudpickle shipping a loop to a process pool) caches
#: ``__slotnames__`` on its class (`copyreg`), which changed every loop's
#: record key in that process; Python 3.13 records a class statement's
#: ``__firstlineno__`` and ``__static_attributes__``, which move with the
#: lines around it.
_CLASS_INTERNALS = frozenset({'__dict__', '__weakref__', '__doc__',
                              '__module__', '__qualname__', '__slots__',
                              '__annotations__', '__dataclass_fields__',
                              '__dataclass_params__', '__match_args__',
                              '__hash__', '__slotnames__', '__firstlineno__',
                              '__static_attributes__'})


def is_user_class(cls):
    """Whether a class is the user's: defined in a user's module (see
    `is_user_module`), or by a class statement found nowhere else (a
    notebook's cell run by ``exec``)."""
    home = sys.modules.get(cls.__module__)
    return home is None or is_user_module(home) or (
        getattr(home, cls.__name__, None) is not cls
        and bool(cls.__flags__ & _HEAP_TYPE))


def function_identity(function, where=None):
    """The hex digest of a function's identity (a strict walk).

    Raises
    ------
    KernelIdentityError
        For a value it reads that cannot be hashed faithfully, naming it.
    """
    where = where or f"kernel function {function.__qualname__!r}"
    return _sha(json.dumps(Walk().function(function, where)))


def digest(tokens):
    """The hex digest of identity tokens (`Walk.function`'s)."""
    return _sha(json.dumps(tokens))


def kernel_identity(functions):
    """The hex digest of several kernel functions' identities, in order."""
    walk = Walk()
    return digest([walk.function(fn, f"kernel function {fn.__qualname__!r}")
                   for fn in functions])


def check_kernel(kernel, block=None):
    """Refuse a kernel that reads what its compiled identity cannot hold.

    Raises
    ------
    KernelIdentityError
        Naming the block (where given), the kernel function and the
        variable, and the way out.
    """
    walk = Walk()
    for role, fn in kernel.functions.items():
        where = (f"kernel {role} {fn.__qualname__!r}" if block is None else
                 f"block '{block}': kernel {role} {fn.__qualname__!r}")
        walk.function(fn, where)
