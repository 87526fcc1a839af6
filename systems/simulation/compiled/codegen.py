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

from systems.errors import RouteNotApplicableError
from systems.simulation.compiled.expressions import (
    expression,
    kernel_call,
    returns_of,
    unpacked,
)
from systems.simulation.compiled.kernels import sources_digest
from systems.simulation.compiled.linear_code import is_linear, linear_lines
from systems.simulation.compiled.sampling_code import (
    discrete_lines,
    held_lines,
)
from systems.simulation.compiled.template import TEMPLATE
from systems.simulation.diagram import Diagram
from systems.simulation.diagram.sampling import sampled_blocks

__all__ = ['Plan', 'plan', 'source', 'importable']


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
    diagram : systems.simulation.diagram.Diagram
    nsampled, nsignals : int
        The loop's sampled blocks, and its blocks' output signals.
    held : list of bool
        Per state, whether it is a sampled block's.
    signal_writes, discrete : list of str
        The lines of ``signals`` that fill the signal array, and the body
        of ``discrete`` (`sampling_code`).
    """

    def __init__(self, loop):
        self.loop, self.diagram = loop, None
        self.kernels, self.lines, self.offsets = [], [], []
        self.calls = []
        self.updates, self.outputs = [], []
        self.nparams, self.digest = 0, None
        self.nsampled = self.nsignals = 0
        self.held = []
        self.signal_writes, self.discrete = [], []


def plan(loop):
    """The generated module's pieces for `loop` (see `Plan`).

    The evaluation order is the numpy path's
    (`systems.simulation.diagram.Diagram`): the same stages, each block's
    inputs the same gathers of the signal vector.

    Raises
    ------
    RouteNotApplicableError
        For a block without a kernel (it names the block), a cycle of
        blocks with feedthrough, or a loop the numpy path does not take.
    """
    diagram = Diagram.of(loop)
    result = Plan(loop)
    result.diagram = diagram
    for block in diagram.blocks:
        own = block.declaration
        if own.sampling is not None and not own.law.compilable:
            raise RouteNotApplicableError(
                f"block '{block.name}' is sampled with python-control's "
                "functions, not a kernel (see blocks.Kernel): the loop runs "
                "on the numpy path")
        if own.sampling is None and own.kernel is None and \
                not is_linear(block):
            raise RouteNotApplicableError(
                f"block '{block.name}' has no kernel (see blocks.Kernel): "
                "the loop runs on the numpy path")
        result.offsets.append(result.nparams)
        result.nparams += own.law.npacked if own.sampling is not None \
            else 0 if own.kernel is None else len(own.kernel.argument_params)
    if diagram.cycles:
        raise RouteNotApplicableError(
            f"the blocks {diagram.cycles[0]} form a cycle of direct "
            "feedthrough (evaluated by fixed-point sweeps on the numpy "
            "numpy path)")
    # Signal names: block outputs, loop inputs, the zero signal.
    names = [f"s{k}" for k in range(diagram.inputs.start)] \
        + [f"u[{m}]" for m in range(diagram.ninputs)] + ['0.0']
    for stage in diagram.stages:
        block = diagram.blocks[stage.blocks[0]]
        if block.declaration.sampling is not None:
            held_lines(block, names, result.lines, result.updates)
        elif block.declaration.kernel is None:
            linear_lines(block, names, result.lines, result.updates)
        else:
            _block_lines(result, block, names, result.lines, result.updates)
    order = sampled_blocks(diagram)
    result.nsampled, result.nsignals = len(order), diagram.inputs.start
    result.held = [False] * diagram.nstates
    for sampled in order:
        for k in range(sampled.block.states.start, sampled.block.states.stop):
            result.held[k] = True
    result.signal_writes = [f"s[{k}] = s{k}"
                            for k in range(diagram.inputs.start)]
    result.discrete = discrete_lines(
        result, order, [f"s[{k}]" for k in range(diagram.inputs.start)]
        + names[diagram.inputs.start:])
    result.outputs = [f"y[{j}] = " + expression(terms, names)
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
    reading = [expression(terms, names) for terms in block.inputs.terms]
    offset = result.offsets[i]
    params = [f"p[{offset + k}]"
              for k in range(len(kernel.argument_params))]
    outputs = names[block.outputs]
    derivatives = [f"dx[{k}]" for k in range(block.states.start,
                                             block.states.stop)]

    def call(role, arguments):
        return kernel_call(result, block, role, arguments, returns_of(
            role, len(outputs), len(derivatives), 'derivatives'))

    lines.append(f"# block {i}: '{block.name}'")
    if kernel.output_and_update is not None:
        lines.append(f"o{i}, d{i} = " + call('output_and_update',
                                             [*states, *reading, *params]))
        lines.append(unpacked(outputs, f"o{i}"))
        updates.append(unpacked(derivatives, f"d{i}"))
        return
    if kernel.output is None:
        lines += [f"{s} = {states[k]}" for k, s in enumerate(outputs)]
    else:
        lines.append(unpacked(outputs, call('output', [
            *states, *(reading if kernel.feedthrough else ()), *params])))
    if kernel.update is not None:
        updates.append(unpacked(derivatives, call(
            'update', [*states, *reading, *params])))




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
    return TEMPLATE.format(
        name=loop.name, imports='\n'.join(imports), jits='\n'.join(jits),
        n=loop.nstates, nu=loop.ninputs, np_=plan_.nparams,
        cache=not injected,
        body=_indented(plan_.lines, 1), ns=plan_.nsampled,
        held=[bool(h) for h in plan_.held] or [False],
        nsig=plan_.nsignals,
        signal_writes=_indented(plan_.signal_writes, 1),
        discrete=_indented(plan_.discrete, 1),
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
