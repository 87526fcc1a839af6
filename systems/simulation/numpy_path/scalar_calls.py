"""Kernels that call functions of one Python number, refused up front.

The numpy path calls a block's kernel once over many columns (a
solution's time points when it rebuilds the outputs, the variants of a
batch, the columns of a finite-difference Jacobian), so a kernel must
broadcast over arrays: arithmetic and numpy's elementwise functions do,
``math.sin`` does not (it takes one number, and fails with numpy's
"only 0-dimensional arrays can be converted to Python scalars", naming
no block, after a whole integration on floats).  `check_kernels` reads,
when the numpy path is built for a loop, which functions each kernel
calls: its code's loads of ``math`` and ``cmath`` attributes, the
functions of those modules it holds by name (``from math import sin``) or
in a closure cell, and the same in every helper of the user's own
modules it reaches; one found raises `ScalarKernelError` naming the
block, the kernel function and the call.  The compiled path (numba
compiles ``math``) and python-control's route (a kernel on floats) run
such a kernel.
"""

import cmath
import dis
import math
import sys
import types

from blocks import declaration
from blocks.provenance import is_user_module
from systems.errors import ScalarKernelError

__all__ = ['check_kernels', 'scalar_calls']

#: Modules whose functions take one Python number.
SCALAR_MODULES = (math, cmath)

_LOADS = {'LOAD_GLOBAL', 'LOAD_NAME', 'LOAD_DEREF', 'LOAD_CLASSDEREF'}
_ATTRIBUTES = {'LOAD_ATTR', 'LOAD_METHOD'}
_MISSING = object()


def _scalar_function(value):
    """``'math.sin'`` for a function of `SCALAR_MODULES`, else None."""
    home = getattr(value, '__self__', None)
    if isinstance(value, types.BuiltinFunctionType) and any(
            home is module for module in SCALAR_MODULES):
        return f"{home.__name__}.{value.__name__}"
    return None


def _followed(value):
    """The Python function a helper runs (a numba dispatcher's own), if
    it is the user's (or the toolbox's) code, else None."""
    value = getattr(value, 'py_func', value)
    if not isinstance(value, types.FunctionType):
        return None
    home = sys.modules.get(value.__module__)
    return value if home is None or is_user_module(home) else None


def _cells(fn):
    cells = {}
    for name, cell in zip(fn.__code__.co_freevars, fn.__closure__ or (),
                          strict=True):
        try:
            cells[name] = cell.cell_contents
        except ValueError:              # a cell not yet filled
            pass
    return cells


def _codes(code):
    """`code` and the code of the functions defined inside it."""
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _codes(const)


def _loaded(fn, code, cells):
    """``(value, attribute or None)`` of each name `code` loads."""
    instructions = list(dis.get_instructions(code))
    for k, instruction in enumerate(instructions):
        if instruction.opname not in _LOADS:
            continue
        name = instruction.argval
        if instruction.opname == 'LOAD_GLOBAL':
            value = fn.__globals__.get(name, _MISSING)
        else:
            value = cells.get(name, fn.__globals__.get(name, _MISSING))
        if value is _MISSING:
            continue
        following = instructions[k + 1] if k + 1 < len(instructions) \
            else None
        attribute = following.argval if following is not None and \
            following.opname in _ATTRIBUTES else None
        yield value, attribute


def scalar_calls(function):
    """What `function` and the user's helpers it reaches call of ``math``
    (and ``cmath``): sorted names such as ``'math.sin'``."""
    found, seen, todo = set(), set(), [function]
    while todo:
        fn = todo.pop()
        if id(fn) in seen:
            continue
        seen.add(id(fn))
        cells = _cells(fn)
        for code in _codes(fn.__code__):
            for value, attribute in _loaded(fn, code, cells):
                if isinstance(value, types.ModuleType) and attribute:
                    value = getattr(value, attribute, None)
                named = _scalar_function(value)
                if named is not None:
                    found.add(named)
                    continue
                helper = _followed(value)
                if helper is not None:
                    todo.append(helper)
    return sorted(found)


def check_kernels(loop):
    """Refuse, naming them, kernels that the numpy path cannot call on
    arrays (see the module notes).

    Raises
    ------
    ScalarKernelError
        For the first block (in the loop's order) whose kernel calls a
        function of ``math`` or ``cmath``, naming the block, the kernel
        function and the calls.
    """
    for sys_ in loop.syslist:
        kernel = declaration(sys_).kernel
        if kernel is None:
            continue
        for fn in kernel.functions.values():
            calls = scalar_calls(fn)
            if calls:
                raise ScalarKernelError(sys_.name, fn.__qualname__, calls)
