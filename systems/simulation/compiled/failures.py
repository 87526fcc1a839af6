"""What numba refuses in a loop's kernels, named (`KernelCompileError`).

numba's own error about a generated module points into its text, not at
the user's block, and runs to a thousand characters.  `named` finds the
kernel at fault by compiling each kernel function alone, with float
arguments, and checking what it returns: a tuple of as many real numbers
as its block has outputs (or states).  This runs only after numba has
refused a module: a loop that compiles pays nothing for it.
"""

import numba
from numba.core import types
from numba.core.errors import NumbaError

from systems.errors import KernelCompileError, KernelReturnCompileError

__all__ = ['named', 'first_line']

#: The way out of a kernel that numba cannot type or lower.
REMEDY = ("a kernel may use arithmetic, numpy's elementwise functions and "
          "helpers marked @blocks.jitable (mark the helpers it calls); or "
          "run the loop with path='numpy'")

#: The way out of a kernel that returns complex (or other) values.
REAL = ("return real floats (the real part, or the magnitude, where a "
        "value is complex by its form only); or run the loop with "
        "path='numpy'")

_NOISE = ('Failed in ', 'During:', 'File "', '>>>', '^', 'There are ')


def first_line(error):
    """numba's reason in one line (for display only: its wording varies
    between versions, nothing may depend on it)."""
    for line in str(error).splitlines():
        line = line.strip()
        if line and not line.startswith(_NOISE):
            return line if len(line) <= 200 else line[:197] + '...'
    return type(error).__name__


def _name(function):
    return getattr(function, '__qualname__', repr(function))


def _returned(call, returned):
    """The error of a kernel that returns `returned` (numba's type)."""
    if len(call.returns) == 1:
        parts = (returned,)
    elif isinstance(returned, types.BaseTuple) and len(returned) == 2:
        parts = tuple(returned)
    else:
        return KernelCompileError(
            call.block, _name(call.function),
            f"returns {returned}, not a pair (outputs, derivatives)",
            "return a tuple of the outputs and a tuple of the derivatives")
    for (what, expected), part in zip(call.returns, parts, strict=True):
        if not isinstance(part, types.BaseTuple):
            return KernelCompileError(
                call.block, _name(call.function),
                f"returns {part}, not a tuple of {what}",
                f"return a tuple of exactly {expected} values")
        if len(part) != expected:
            return KernelReturnCompileError.of(
                call.block, call.function, what, len(part), expected)
        for value in part:
            if not isinstance(value, types.Float | types.Integer
                              | types.Boolean):
                return KernelCompileError(
                    call.block, _name(call.function),
                    f"returns {value} {what}", REAL)
    return None


def _alone(call):
    """The `KernelCompileError` of one kernel function, or None."""
    dispatcher = numba.njit(call.function, error_model='numpy')
    try:
        dispatcher.compile((types.float64,) * call.nargs)
    except Exception as error:      # NumbaError, or its lowering's own
        return KernelCompileError(call.block, _name(call.function),
                                  f"does not compile: {first_line(error)}",
                                  REMEDY)
    return _returned(call, dispatcher.nopython_signatures[-1].return_type)


def named(plan, error):
    """The `KernelCompileError` of a plan whose module failed to compile.

    Parameters
    ----------
    plan : codegen.Plan
    error : Exception
        What running the module raised.

    Returns
    -------
    KernelCompileError or None
        The error of the first kernel that does not compile alone or
        returns what its block does not take; else, for an error of
        numba's (`NumbaError`), the loop's; else None (not numba's
        refusal: the caller raises `error` itself).
    """
    for call in plan.calls:
        found = _alone(call)
        if found is not None:
            return found
    if not isinstance(error, NumbaError):
        return None
    return KernelCompileError(
        None, None, f"numba refused the generated module of loop "
        f"'{plan.loop.name}' though each kernel compiles alone: "
        f"{first_line(error)}", REMEDY)
