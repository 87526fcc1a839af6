"""Pieces of generated source text the code generators share.

Signals are named by where they live (``s<k>`` locals, ``s[<k>]`` in an
array, ``u[m]`` the loop inputs, ``0.0`` the zero signal); a gather of
the signal vector is a sum of gains times names; a kernel function is
called by its generated name ``k<i>_<role>``, imported once per module.
"""

from typing import NamedTuple

__all__ = ['Call', 'expression', 'unpacked', 'kernel_call', 'returns_of']


class Call(NamedTuple):
    """One kernel function the generated module calls, and what it must
    return (`systems.simulation.compiled.failures` checks it alone).

    Attributes
    ----------
    block : str
        The block's name.
    role : str
        'output', 'update' or 'output_and_update'.
    function : callable
    nargs : int
        Its argument count (``t`` included).
    returns : tuple of (str, int)
        What it returns: ``(('outputs', ny),)``, ``(('derivatives', nx),)``
        or both, for output_and_update, as a pair of tuples.
    """

    block: str
    role: str
    function: object
    nargs: int
    returns: tuple


def expression(terms, names):
    """A gather row ``sum(gain * signal)`` as source text."""
    parts = []
    for index, gain in terms:
        name = names[index]
        parts.append(name if gain == 1.0 else f"-{name}" if gain == -1.0
                     else f"{gain!r} * {name}")
    return ' + '.join(parts).replace('+ -', '- ') if parts else '0.0'


def unpacked(targets, value):
    """``a, b = value``: numba refuses a tuple of another length when it
    compiles (`loop.kernel_loop` names the kernel)."""
    if not targets:
        return f"() = {value}"
    return f"{', '.join(targets)}{',' if len(targets) == 1 else ''} = {value}"


def returns_of(role, noutputs, nstates, what):
    """What kernel function `role` returns (`Call.returns`): outputs,
    `what` (``'derivatives'``, or a discrete kernel's next
    ``'states'``), or both."""
    if role == 'output':
        return (('outputs', noutputs),)
    if role == 'update':
        return ((what, nstates),)
    return (('outputs', noutputs), (what, nstates))


def kernel_call(plan, block, role, arguments, returns):
    """The call of block `block`'s kernel function `role` on `arguments`
    (source texts), the function imported once (`plan.kernels`) and
    checked alone where numba refuses the module (`plan.calls`).

    `returns` is what it returns (see `codegen.Call`).
    """
    kernel = block.declaration.kernel or block.declaration.law.kernel
    name = f"k{block.index}_{role}"
    function = getattr(kernel, role)
    if all(known != name for known, _ in plan.kernels):
        plan.kernels.append((name, function))
        plan.calls.append(Call(block.name, role, function,
                               1 + len(arguments), returns))
    return f"{name}(t, {', '.join(arguments)})"
