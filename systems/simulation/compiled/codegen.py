"""Source code of a loop's compiled right-hand side, from its interconnect.

The interconnect stays the one description of the diagram: its blocks,
their kernels and declarations, its connection, input and output maps and
the evaluation order of its diagram (`systems.simulation.diagram`) are turned
into the text of a Python module that numba compiles and caches:

* ``evaluate(t, x, p, u, dx, y)``: every block's outputs in evaluation
  order, each a call of its kernel, into local variables (``s<k>`` for
  signal k); then, into ``dx``, the state derivatives (a fused kernel's
  come from its one call); into ``y``, the loop's outputs;
* ``rhs`` and ``jacobian``: CVODE's callbacks (a forward-difference
  Jacobian, one right-hand side per column, as SUNDIALS' own);
* ``odeint_rhs`` and ``odeint_jacobian``: the same for
  `scipy.integrate.odeint` (LSODA), called from its Fortran loop;
* ``outputs``: the loop's outputs at every reported time.

Parameters live in the run's buffer (``p``), so new values never change
the text; the connections' gains are constants of the text (they are the
structure).  A block without a kernel, or a cycle through blocks with
feedthrough, makes the loop `RouteNotApplicableError`.
"""

import hashlib
import importlib
import textwrap
from typing import NamedTuple

from systems.errors import RouteNotApplicableError
from systems.simulation.compiled.kernels import sources_digest
from systems.simulation.diagram import Diagram

__all__ = ['Plan', 'Call', 'plan', 'source', 'importable']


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


class Plan:
    """What the generated module is made of (see `plan`).

    Attributes
    ----------
    kernels : list of (str, function)
        The generated module's name and the Python function, per kernel
        function used.
    calls : list of Call
        The same kernel functions, with their blocks and return counts.
    lines : list of str
        The body of ``evaluate``.
    updates : list of str
        The lines of ``evaluate`` that write the state derivatives.
    outputs : list of str
        The lines of ``evaluate`` that write the loop's outputs.
    nparams : int
        Length of the packed parameter vector.
    offsets : list of int
        Where each block's packed parameters start in it.
    digest : str
        Hash of the text, the kernels' identities and the toolbox's
        compiled sources (`kernels.sources_digest`): the module's name.
    """

    def __init__(self, loop):
        self.loop = loop
        self.kernels, self.lines, self.offsets = [], [], []
        self.calls = []
        self.updates, self.outputs = [], []
        self.nparams, self.digest = 0, None


def _expression(terms, names):
    """A gather row ``sum(gain * signal)`` as source text."""
    parts = []
    for index, gain in terms:
        name = names[index]
        parts.append(name if gain == 1.0 else f"-{name}" if gain == -1.0
                     else f"{gain!r} * {name}")
    return ' + '.join(parts).replace('+ -', '- ') if parts else '0.0'


def plan(loop):
    """The generated module's pieces for `loop` (see `Plan`).

    The evaluation order is the numpy path's
    (`systems.simulation.diagram.Diagram`): the same stages, each block's
    inputs the same gathers of the signal vector.

    Raises
    ------
    RouteNotApplicableError
        For a block without a kernel (it names the block), a cycle of
        blocks with feedthrough, or a loop the fast path does not take.
    """
    diagram = Diagram.of(loop)
    result = Plan(loop)
    for block in diagram.blocks:
        if block.declaration.kernel is None:
            raise RouteNotApplicableError(
                f"block '{block.name}' has no kernel (see blocks.Kernel): "
                "the loop runs on the numpy fast path")
        result.offsets.append(result.nparams)
        result.nparams += len(block.declaration.kernel.argument_params)
    if diagram.cycles:
        raise RouteNotApplicableError(
            f"the blocks {diagram.cycles[0]} form a cycle of direct "
            "feedthrough (evaluated by fixed-point sweeps on the numpy "
            "fast path)")
    # Signal names: block outputs, loop inputs, the zero signal.
    names = [f"s{k}" for k in range(diagram.inputs.start)] \
        + [f"u[{m}]" for m in range(diagram.ninputs)] + ['0.0']
    for stage in diagram.stages:
        block = diagram.blocks[stage.blocks[0]]
        _block_lines(result, block, names, result.lines, result.updates)
    result.outputs = [f"y[{j}] = " + _expression(terms, names)
                      for j, terms in enumerate(diagram.outputs.terms)]
    text = source(result)
    result.digest = hashlib.sha256(
        (text + sources_digest([f for _, f in result.kernels])).encode()
    ).hexdigest()[:20]
    return result


def _block_lines(result, block, names, lines, updates):
    """One block's kernel calls: its outputs into `lines`, its update."""
    i, kernel = block.index, block.declaration.kernel
    states = [f"x[{k}]" for k in range(block.states.start,
                                       block.states.stop)]
    reading = [_expression(terms, names) for terms in block.inputs.terms]
    offset = result.offsets[i]
    params = [f"p[{offset + k}]"
              for k in range(len(kernel.argument_params))]
    outputs = names[block.outputs]
    derivatives = [f"dx[{k}]" for k in range(block.states.start,
                                             block.states.stop)]

    def call(role, arguments):
        name = f"k{i}_{role}"
        result.kernels.append((name, getattr(kernel, role)))
        returns = {'output': (('outputs', len(outputs)),),
                   'update': (('derivatives', len(derivatives)),)}.get(
            role, (('outputs', len(outputs)),
                   ('derivatives', len(derivatives))))
        result.calls.append(Call(block.name, role, getattr(kernel, role),
                                 1 + len(arguments), returns))
        return f"{name}(t, {', '.join(arguments)})"

    lines.append(f"# block {i}: '{block.name}'")
    if kernel.output_and_update is not None:
        lines.append(f"o{i}, d{i} = " + call('output_and_update',
                                             [*states, *reading, *params]))
        lines.append(_unpacked(outputs, f"o{i}"))
        updates.append(_unpacked(derivatives, f"d{i}"))
        return
    if kernel.output is None:
        lines += [f"{s} = {states[k]}" for k, s in enumerate(outputs)]
    else:
        lines.append(_unpacked(outputs, call('output', [
            *states, *(reading if kernel.feedthrough else ()), *params])))
    if kernel.update is not None:
        updates.append(_unpacked(derivatives, call(
            'update', [*states, *reading, *params])))


def _unpacked(targets, value):
    """``a, b = value``: numba refuses a tuple of another length when it
    compiles (`loop.kernel_loop` names the kernel)."""
    if not targets:
        return f"() = {value}"
    return f"{', '.join(targets)}{',' if len(targets) == 1 else ''} = {value}"


_TEMPLATE = '''\
"""Generated by systems.simulation.compiled.codegen for loop {name!r}.

Do not edit.
"""

import numpy as np
from numba import carray, cfunc, njit, types

from systems.simulation.compiled import runtime
{imports}

{jits}

N, NU, NP = {n}, {nu}, {np_}


@njit(cache={cache}, error_model='numpy')
def evaluate(t, x, p, u, dx, y, want_dx, want_y):
{body}
    if want_dx:
{updates}
    if want_y:
{outputs}


@njit(cache={cache}, error_model='numpy')
def rhs_into(t, x, dx, buffer):
    p, T, U = runtime.parts(buffer, NP)
    u = np.empty(max(NU, 1))
    runtime.interpolate(T, U, NU, t, u)
    evaluate(t, x, p, u, dx, dx, True, False)


_RHS = types.intc(types.float64, types.voidptr, types.voidptr,
                  types.voidptr)
_JAC = types.intc(types.float64, types.voidptr, types.voidptr,
                  types.voidptr, types.voidptr, types.voidptr,
                  types.voidptr, types.voidptr)


@cfunc(_RHS, cache={cache}, error_model='numpy')
def rhs(t, y, ydot, data):
    # Division by zero gives inf here (numpy's error model: a compiled
    # callback cannot raise); a derivative that is not finite is reported
    # to CVODE as a recoverable failure (it retries a smaller step) and
    # counted in the buffer, for the error the run ends with.
    nT = np.int64(carray(data, runtime.HEADER, np.float64)[2])
    buffer = carray(data, runtime.HEADER + NP + (NU + 1) * nT, np.float64)
    dx = runtime.array_of(data, 0, ydot, N)
    rhs_into(t, runtime.array_of(data, 0, y, N), dx, buffer)
    for i in range(N):
        if not abs(dx[i]) < np.inf:
            buffer[runtime.NOT_FINITE] += 1.0
            return 1
    return 0


@njit(cache={cache}, error_model='numpy')
def difference_jacobian(t, x, f0, work, fj, buffer, J):
    # Forward differences into J (flat; J[i + j * N] is entry (i, j): the
    # column-major layout of CVODE's dense matrix, and, read row by row,
    # odeint's col_deriv form), increments as SUNDIALS' dense difference
    # quotient: sqrt(unit roundoff) * max(|x_j|, 1e-5); one right-hand
    # side per column.  Whether every entry is finite.
    for k in range(N):
        work[k] = x[k]
    finite = True
    for j in range(N):
        xj = x[j]
        increment = 1.4901161193847656e-08 * max(abs(xj), 1e-5)
        work[j] = xj + increment
        rhs_into(t, work, fj, buffer)
        work[j] = xj
        inverse = 1.0 / ((xj + increment) - xj)
        for i in range(N):
            J[i + j * N] = (fj[i] - f0[i]) * inverse
            if not abs(J[i + j * N]) < np.inf:
                finite = False
    return finite


@cfunc(_JAC, cache={cache}, error_model='numpy')
def jacobian(t, y, fy, J, data, tmp1, tmp2, tmp3):
    # CVODE's Jacobian; one that is not finite is a recoverable failure,
    # counted in the buffer (as `rhs`).
    nT = np.int64(carray(data, runtime.HEADER, np.float64)[2])
    buffer = carray(data, runtime.HEADER + NP + (NU + 1) * nT, np.float64)
    if difference_jacobian(t, runtime.array_of(data, 0, y, N),
                           runtime.array_of(data, 0, fy, N),
                           runtime.array_of(data, 0, tmp1, N),
                           runtime.array_of(data, 0, tmp2, N), buffer,
                           runtime.array_of(data, 1, J, N * N)):
        return 0
    buffer[runtime.NOT_FINITE] += 1.0
    return 1


@njit(cache={cache}, error_model='numpy')
def outputs(times, X, buffer, Y):
    """The loop's outputs Y (noutputs, m) at the times, states X (m, n)."""
    p, T, U = runtime.parts(buffer, NP)
    u = np.empty(max(NU, 1))
    dx = np.empty(N)
    y = np.empty(Y.shape[0])
    for j in range(times.shape[0]):
        runtime.interpolate(T, U, NU, times[j], u)
        evaluate(times[j], X[j], p, u, dx, y, False, True)
        for i in range(Y.shape[0]):
            Y[i, j] = y[i]


@njit(cache={cache}, error_model='numpy')
def odeint_frozen(t, x, bounds, fault, call):
    # Whether a run of odeint is frozen: its derivatives are 0 from the
    # first call, with `fault[0]` 0 (-1: never), that is given a state
    # past its bound or not finite, or where the stall rule holds for the
    # right-hand side's calls, at least LSODA's steps (fault: 0 or 1, the
    # time, the calls, t0, the span, the budget), so that LSODA ends
    # quickly after a fault (systems.simulation.routes.odeint makes the report
    # again, unfrozen, up to there).
    if fault[0] == 0.0:
        fault[2] += call
        if runtime.stall_code(np.int64(fault[2]), t - fault[3], fault[4],
                              np.int64(fault[5])) != 0:
            fault[0] = 1.0
        for i in range(N):
            if not abs(x[i]) <= bounds[i]:
                fault[0] = 1.0
        if fault[0] > 0.0:
            fault[1] = t
    return fault[0] > 0.0


@njit(cache={cache}, error_model='numpy')
def odeint_rhs(t, x, buffer, dx, bounds, fault):
    # scipy.integrate.odeint's right-hand side (tfirst=True), into `dx`
    # (given back: odeint copies it; boxing an array given costs less than
    # a new one).  A derivative that is not finite is counted in the
    # buffer, for the error the run ends with (LSODA has no recoverable
    # failure).
    if odeint_frozen(t, x, bounds, fault, 1.0):
        dx[:] = 0.0
        return dx
    rhs_into(t, x, dx, buffer)
    for i in range(N):
        if not abs(dx[i]) < np.inf:
            buffer[runtime.NOT_FINITE] += 1.0
            break
    return dx


@njit(cache={cache}, error_model='numpy')
def odeint_jacobian(t, x, buffer, f0, bounds, fault):
    # odeint's Dfun (tfirst=True, col_deriv=True: row j holds column j of
    # the Jacobian); `f0` (odeint_rhs's `dx`) is free between calls.
    J = np.zeros((N, N))
    if odeint_frozen(t, x, bounds, fault, 0.0):
        return J
    rhs_into(t, x, f0, buffer)
    difference_jacobian(t, x, f0, np.empty(N), np.empty(N), buffer,
                        J.reshape(N * N))
    return J
'''


def _indented(lines, depth):
    return textwrap.indent('\n'.join(lines) or 'pass', '    ' * depth)


def source(plan_, injected=False):
    """The generated module's text.

    Kernels are imported by their names, or, with `injected`, expected as
    globals ``_k<i>_<role>`` put in the module's namespace before it runs
    (a kernel defined in a notebook cannot be imported; such a module is
    not cached by numba).
    """
    imports, jits = [], []
    for name, function in plan_.kernels:
        module, qualname = function.__module__, function.__qualname__
        if not injected:
            imports.append(f"from {module} import {qualname} as _{name}")
        jits.append(f"{name} = njit(_{name}, error_model='numpy')")
    loop = plan_.loop
    return _TEMPLATE.format(
        name=loop.name, imports='\n'.join(imports), jits='\n'.join(jits),
        n=loop.nstates, nu=loop.ninputs, np_=plan_.nparams,
        cache=not injected,
        body=_indented(plan_.lines, 1),
        updates=_indented(plan_.updates, 2),
        outputs=_indented(plan_.outputs, 2))


def importable(function):
    """Whether a generated module can import `function` by its name."""
    module, qualname = function.__module__, function.__qualname__
    if module in (None, '__main__') or '<' in qualname or '.' in qualname:
        return False
    try:
        return getattr(importlib.import_module(module), qualname) is function
    except (ImportError, AttributeError):
        return False
