"""A block's equations as a kernel: one form for Python, arrays and numba.

A `Kernel` holds a block's equations once, as functions of scalar
arguments that return tuples: ``t``, then the states, then (for an update,
or an output with feedthrough) the inputs, then the parameters, each by
name.  The same function runs on Python floats (python-control's calls,
through the thin wrappers `Block` makes), broadcasts over arrays of
signals (a time or variant axis) and compiles with numba (the compiled
path).  It may call numpy's elementwise functions (``np.sin``, ...),
arithmetic, and helpers marked with `jitable`; nothing else.  ``math``'s
functions take one Python number: the compiled path (numba) and
python-control's route run them, the numpy path, which calls a kernel on
arrays, refuses such a kernel before any step
(`systems.errors.ScalarKernelError`, naming the block and the call).
"""

import dis
import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from .checks import gain_matrix
from .identity import check_kernel

__all__ = ['Kernel', 'Expansion', 'jitable', 'saturate', 'entries',
           'JITABLE', 'PRIMITIVES', 'GAIN_3X3', 'KernelError',
           'KernelReturnError']

class KernelError(ValueError):
    """A block's kernel function that cannot run as it is written.

    Attributes
    ----------
    block : str
        The block's name.
    function : str
        The kernel function's qualified name.
    reason : str
        What is wrong, in a line.
    remedy : str
        The way out.
    """

    def __init__(self, block, function, reason, remedy):
        self.block, self.function = block, function
        self.reason, self.remedy = reason, remedy
        named = (f"block '{block}': " if block is not None else '') + (
            f"kernel {function} " if function is not None else '')
        super().__init__(f"{named}{reason}; {remedy}")

    def __reduce__(self):           # pickled back from worker processes
        return type(self), (self.block, self.function, self.reason,
                            self.remedy)


class KernelReturnError(KernelError):
    """A kernel function returns another count of values than its block
    has outputs (or states, for an update); see `returned`."""

    @classmethod
    def of(cls, block, function, what, got, expected):
        """The error of a kernel that gave `got` `what` for `expected`."""
        name = getattr(function, '__qualname__', function)
        per = 'output' if what == 'outputs' else 'state'
        return cls(block, name, f"returns {got} {what}, expected "
                   f"{expected}", f"return a tuple of exactly {expected} "
                   f"values, one per {per} of the block")


#: The types of complex scalars (numpy's and Python's).
_COMPLEX = frozenset({complex, np.complex64, np.complex128, np.clongdouble})


def _complex_among(values):
    # One pass over the types (this runs at every kernel call of the numpy
    # path): complex scalars by type, arrays (the column path) by dtype.
    types = set(map(type, values))
    if not _COMPLEX.isdisjoint(types):
        return True
    return np.ndarray in types and any(
        value.dtype.kind == 'c' for value in values
        if type(value) is np.ndarray)


def returned(values, expected, block, function, what):
    """`values`, if it holds `expected` real entries.

    Raises `KernelReturnError` naming the block and the function for
    another count or for a value that is not a tuple (a bare number), and
    `KernelError` for complex values (which a float signal would lose the
    imaginary part of, silently).
    """
    if not isinstance(values, (tuple, list)):     # a number or an array
        name = getattr(function, '__qualname__', function)
        raise KernelReturnError(
            block, name, f"returns a {type(values).__name__}, not a tuple "
            f"of {what}", f"return a tuple of exactly {expected} values, "
            "e.g. (value,) for one")
    if len(values) != expected:
        raise KernelReturnError.of(block, function, what, len(values),
                                   expected)
    if _complex_among(values):
        raise KernelError(
            block, getattr(function, '__qualname__', function),
            f"returns complex {what}", "return real numbers (signals and "
            "states are real; take .real or abs() where meant)")
    return values


#: Helpers that kernels call, in plain Python here and compiled by the
#: compiled path (which registers them with numba when it first runs).
JITABLE = []

#: Kernel primitives: Python implementation -> scalar implementation the
#: compiled path gives numba (see `saturate`).
PRIMITIVES = {}


def jitable(function):
    """Mark a helper that kernels call, so that the compiled path can too.

    Returns `function` unchanged: in Python it costs nothing.  It must
    obey the kernel rules (scalar arguments, arithmetic, numpy's
    elementwise functions, other `jitable` helpers, a tuple or a number
    returned).
    """
    JITABLE.append(function)
    return function


def _saturate_scalar(value, limit):
    return min(max(value, -limit), limit)


def saturate(value, limit):
    """``value`` clipped to ``[-limit, limit]`` (a kernel primitive).

    On Python floats the builtins (five times cheaper than numpy's ufuncs
    on scalars), on arrays numpy's; the compiled path uses the scalar form.
    """
    if isinstance(value, float) and isinstance(limit, float):
        return _saturate_scalar(value, limit)
    return np.minimum(np.maximum(value, -limit), limit)


PRIMITIVES[saturate] = _saturate_scalar


def entries(signals):
    """The entries of a state or input vector, ready to unpack.

    A 1-D array gives Python floats (arithmetic on them costs about a
    third of numpy scalars'); a 2-D array (signals over a time or variant
    axis) gives its rows.
    """
    return signals.tolist() if getattr(signals, 'ndim', 2) == 1 else signals


@functools.cache
def _reads_first_argument(code):
    """Whether code reads its first positional argument (None, no code:
    taken to)."""
    if code is None or code.co_argcount == 0:
        return True
    name = code.co_varnames[0]
    return name in code.co_cellvars or any(
        instruction.argval == name and instruction.opname.startswith('LOAD')
        for instruction in dis.get_instructions(code))


@dataclass(frozen=True)
class Expansion:
    """A parameter that a kernel receives as several scalar arguments.

    Attributes
    ----------
    names : tuple of str
        The kernel's argument names for the entries, in order.
    expand : callable
        ``expand(value) -> tuple of floats`` (as many as `names`), from
        the parameter's value as the block's ``params`` hold it.
    """

    names: tuple
    expand: Callable


def _gain_entries(value):
    if np.ndim(value) == 0:
        g = float(value)
        return (g, 0.0, 0.0, 0.0, g, 0.0, 0.0, 0.0, g)
    return tuple(gain_matrix(value, check=False).ravel().tolist())


#: A 3x3 gain (a scalar, a 3-vector for the diagonal or a matrix) as its
#: nine entries ``G11, G12, ..., G33``, row by row.
GAIN_3X3 = Expansion(tuple(f'{name}{r}{c}' for name in ('G',)
                           for r in (1, 2, 3) for c in (1, 2, 3)),
                     _gain_entries)


@dataclass(frozen=True)
class Kernel:
    """A block's equations as scalar-argument functions returning tuples.

    Give either `output_and_update` (outputs and state derivatives from one
    call, for a block with feedthrough whose two phases share their
    terms), or `update` and `output` separately (`output` None: the
    outputs are the states).

    Parameters
    ----------
    params : tuple of str
        Names of the block parameters the kernel takes, in its argument
        order (after the signals).
    update : callable, optional
        ``update(t, *states, *inputs, *params) -> tuple`` of the state
        derivatives.
    output : callable, optional
        ``output(t, *states, *inputs, *params) -> tuple`` of the outputs;
        without inputs, ``output(t, *states, *params)``, when
        `feedthrough` is False.
    output_and_update : callable, optional
        ``(t, *states, *inputs, *params) -> (outputs, derivatives)``.
    feedthrough : bool, optional
        Whether `output` takes the inputs (True unless given; False where
        `output` is None).
    expansions : dict, optional
        Parameter name to `Expansion`, for parameters that the kernel
        takes as several scalars (``Gamma`` as its nine entries).

    Raises
    ------
    blocks.KernelIdentityError
        Where a function reads a value that its compiled identity cannot
        hold (`blocks.identity`): the values of closure cells and of the
        module constants a kernel reads are compiled into it, so they must
        be numbers, strings, tuples, arrays or functions; a list, dict or
        other object is refused, naming it (make it a parameter).
    """

    params: tuple = ()
    update: Callable = None
    output: Callable = None
    output_and_update: Callable = None
    feedthrough: bool = None
    expansions: Mapping = field(default_factory=dict)

    def __post_init__(self):
        if self.output_and_update is not None:
            if self.update is not None or self.output is not None:
                raise ValueError("give a kernel either output_and_update "
                                 "or update and output, not both")
            if self.feedthrough is False:
                raise ValueError("a kernel with output_and_update reads "
                                 "its inputs: it has feedthrough")
            feedthrough = True
        elif self.output is None:
            if self.feedthrough:
                raise ValueError("a kernel without an output function "
                                 "(outputs = states) has no feedthrough")
            feedthrough = False
        else:
            feedthrough = (True if self.feedthrough is None
                           else bool(self.feedthrough))
        object.__setattr__(self, 'feedthrough', feedthrough)
        object.__setattr__(self, 'params', tuple(self.params))
        object.__setattr__(self, 'expansions', dict(self.expansions))
        unknown = set(self.expansions) - set(self.params)
        if unknown:
            raise ValueError(f"expansions of parameters the kernel does not "
                             f"take: {sorted(unknown)}")
        check_kernel(self)

    def reads_time(self):
        """Whether one of its functions reads its time argument ``t``.

        A kernel that does can move its outputs in time with no state to
        feel it (a pulse of its own), which a solver's steps may step
        over: `systems.simulate`'s ``resolve_extremes`` then reports such
        a loop on a grid of that resolution besides its steps.  Read from
        each function's code, on the safe side: a function that passes
        ``t`` on (to a helper, say), takes it among ``*args``, or has no
        Python code to read, counts as reading it.
        """
        return any(_reads_first_argument(getattr(function, '__code__', None))
                   for function in (self.update, self.output,
                                    self.output_and_update)
                   if function is not None)

    @property
    def argument_params(self):
        """The kernel's parameter argument names, expansions expanded."""
        names = []
        for name in self.params:
            expansion = self.expansions.get(name)
            names += [name] if expansion is None else list(expansion.names)
        return tuple(names)

    def pack(self, values):
        """Parameter values (in `params` order) as the kernel's scalars.

        Raises
        ------
        TypeError
            For a value that is not one real number (or what its
            expansion takes), naming the parameter.
        """
        packed = []
        for name, value in zip(self.params, values, strict=True):
            expansion = self.expansions.get(name)
            try:
                if expansion is None:
                    packed.append(float(value))
                else:
                    packed += expansion.expand(value)
            except (TypeError, ValueError) as error:
                raise TypeError(
                    f"kernel parameter {name!r} must be "
                    f"{'a real number' if expansion is None else 'numeric'}"
                    f", got {value!r:.60} ({error})") from None
        return tuple(packed)

    @property
    def functions(self):
        """The kernel's functions that are given, by role."""
        return {role: fn for role, fn in (
            ('update', self.update), ('output', self.output),
            ('output_and_update', self.output_and_update)) if fn is not None}
