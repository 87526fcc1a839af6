"""Block evaluation for one run: the right-hand side on Python floats.

`scalar_rhs` builds the loop's right-hand side ``f(t, x)`` from a
`Diagram`: one evaluation of each block's outputs per call, in the order
of its stages (a cycle stage by fixed-point sweeps, see `graph`), then
each block's derivative.  How a block is evaluated follows what it is:

* a block with a kernel (`blocks.Kernel`): its functions are called
  directly on Python floats, ``fn(t, *states, *inputs, *packed)``, with
  the parameters packed once per run; a fused ``output_and_update`` is
  called once, after its inputs are final (it implies feedthrough), and
  gives the derivative too;
* a linear block (`StateSpace`): ``C x + D u`` and ``A x + B u``;
* any other block: python-control's own ``outfcn(t, x, u, params)`` and
  ``updfcn``, with numpy arrays and its parameter dict (a nested
  interconnect: its ``_out`` and ``_rhs``, as python-control calls them).

A block without feedthrough gets its outputs from its states first (its
inputs are not final then: it is given zeros, which by its declaration it
does not read; `systems.simulation.probe` checks that), and its update
later.  Block functions never see the solver's arrays: the state is
copied once per call (a list for kernels, an array whose views the other
blocks get), as python-control copies it, so that a block clamping its
own state in place is seen by its later calls in the same right-hand
side.  Such side effects are why every block without a kernel that has
states and an output function is evaluated in every call, as
python-control evaluates it, even where no update reads its outputs.
"""

import operator
from typing import NamedTuple

import control as ct
import numpy as np

from blocks.kernel import returned
from systems.errors import AlgebraicLoopError, SimulationError
from systems.simulation.diagram.graph import python_control_functions

__all__ = ['scalar_rhs', 'scalar_signals', 'kind', 'evaluated',
           'unsettled']


def kind(block):
    """'sampled', 'kernel', 'linear' or 'plain': how a `BlockSlice` is
    evaluated (a sampled block between its samples: its held outputs,
    its states standing still)."""
    sys = block.system
    if block.declaration.sampling is not None:
        return 'sampled'
    if block.declaration.kernel is not None:
        return 'kernel'
    if isinstance(sys, ct.StateSpace) and not isinstance(
            sys, ct.InterconnectedSystem):
        return 'linear'
    return 'plain'


def evaluated(diagram, block, kinds):
    """Whether a right-hand side evaluates `block`'s outputs.

    Where an update needs them, where the call gives its derivative too
    (a fused kernel with feedthrough), and for a block without a kernel
    that has states and an output function (python-control calls it
    before the update; it may write into its state).
    """
    k = kinds[block.index]
    kernel = block.declaration.kernel
    return (diagram.needed[block.index] or (
        block.nstates > 0 and (
            (k == 'kernel' and kernel.output_and_update is not None
             and block.feedthrough)
            or (k == 'plain' and python_control_functions(
                block.system)[1] is not None))))


def unsettled(diagram, stage, t, inputs):
    """The error of a cycle whose sweeps did not settle."""
    names = [diagram.blocks[i].name for i in stage.blocks]
    quoted = ', '.join(f"'{n}'" for n in names)
    values = np.concatenate([np.ravel(np.asarray(u, dtype=float))
                             for u in inputs]) if inputs else np.zeros(0)
    if not np.all(np.isfinite(values)):
        return SimulationError(
            f"the signals of the cycle through blocks {quoted} are not "
            f"finite at t = {np.min(t):.6g} (a block returned NaN or inf)")
    return AlgebraicLoopError(
        f"algebraic loop at t = {np.min(t):.6g}: the signals of the cycle "
        f"through blocks {quoted} did not settle in {diagram.sweeps} "
        "sweeps (python-control's rule); declare which inputs each output "
        "reads (blocks.Block(..., feedthrough=...)) if the cycle is not "
        "one, or break it with a block that has states", names)


def _getter(gather):
    """``sig`` (a list) -> tuple of the gathered inputs."""
    picks = gather.picks
    if picks is not None:
        if not picks:
            return lambda sig: ()
        if len(picks) == 1:
            k = picks[0]
            return lambda sig: (sig[k],)
        return operator.itemgetter(*picks)
    terms = gather.terms

    def get(sig):
        values = []
        for row in terms:
            total = 0.0
            for k, gain in row:
                total += gain * sig[k]
            values.append(total)
        return tuple(values)

    return get


class _Scalar(NamedTuple):
    """One block's evaluation on floats.

    ``output(t, xl, xa, sig, dx, u)`` writes its outputs into ``sig`` (and
    its derivative into ``dx`` for a fused kernel with feedthrough) from
    inputs `u`; ``update(t, xl, xa, sig, dx)`` writes its derivative, or
    is None; ``get(sig)`` gathers its inputs.
    """

    output: object
    update: object
    get: object


def _wrong_size(name, what, got, expected):
    return ValueError(f"block '{name}' returned {got} {what}, expected "
                      f"{expected}")


def _kernel(b, kp):
    """Block b's kernel calls on the scalar path, parameters `kp` packed.

    Made anew for every run: the values a kernel returns are checked in
    full (`blocks.kernel.returned`: a tuple, their count, real) at its
    first call of the run, and their count and kind (a tuple) at every
    call, which costs next to nothing; complex values that appear only
    later in a run meet numpy's own ComplexWarning.
    """
    kernel, name = b.declaration.kernel, b.name
    a, z, ny = b.outputs.start, b.outputs.stop, b.noutputs
    c, d, nx = b.states.start, b.states.stop, b.nstates
    get = _getter(b.inputs)
    both, upd, out = kernel.output_and_update, kernel.update, kernel.output
    fresh = {'output': True, 'update': True}

    def check(values, expected, function, what, role):
        fresh[role] = False
        return returned(values, expected, name, function, what)

    if both is not None:
        def output(t, xl, xa, sig, dx, u):
            y, dxb = both(t, *xl[c:d], *u, *kp)
            if fresh['output'] or type(y) is not tuple or len(y) != ny \
                    or type(dxb) is not tuple or len(dxb) != nx:
                check(y, ny, both, 'outputs', 'output')
                check(dxb, nx, both, 'derivatives', 'output')
            sig[a:z] = y
            if b.feedthrough:
                dx[c:d] = dxb

        def update(t, xl, xa, sig, dx):
            # Declared without feedthrough: the derivative once the inputs
            # are final (the outputs came from zeros).
            dxb = both(t, *xl[c:d], *get(sig), *kp)[1]
            if fresh['update'] or type(dxb) is not tuple or len(dxb) != nx:
                check(dxb, nx, both, 'derivatives', 'update')
            dx[c:d] = dxb

        return _Scalar(output, None if b.feedthrough or not nx else update,
                       get)
    if out is None:
        def output(t, xl, xa, sig, dx, u):
            sig[a:z] = xl[c:c + ny]
    else:
        def output(t, xl, xa, sig, dx, u):
            y = out(t, *xl[c:d], *u, *kp) if kernel.feedthrough \
                else out(t, *xl[c:d], *kp)
            if fresh['output'] or type(y) is not tuple or len(y) != ny:
                check(y, ny, out, 'outputs', 'output')
            sig[a:z] = y
    update = None
    if upd is not None and nx:
        def update(t, xl, xa, sig, dx):
            dxb = upd(t, *xl[c:d], *get(sig), *kp)
            if fresh['update'] or type(dxb) is not tuple or len(dxb) != nx:
                check(dxb, nx, upd, 'derivatives', 'update')
            dx[c:d] = dxb
    return _Scalar(output, update, get)


def _linear(b):
    sys = b.system
    A, B, C, D = (np.asarray(m, dtype=float)
                  for m in (sys.A, sys.B, sys.C, sys.D))
    a, z = b.outputs.start, b.outputs.stop
    c, d = b.states.start, b.states.stop
    get = _getter(b.inputs)

    def output(t, xl, xa, sig, dx, u):
        sig[a:z] = (C @ xa[c:d] + D @ np.array(u, dtype=float)).tolist()

    def update(t, xl, xa, sig, dx):
        dx[c:d] = (A @ xa[c:d] + B @ np.array(get(sig), dtype=float)).tolist()

    return _Scalar(output, update if b.nstates else None, get)


def _sampled(b):
    """A sampled block between samples: its outputs the held ones, after
    its law's states; no derivative (its states stand still)."""
    a, z = b.outputs.start, b.outputs.stop
    start = b.states.start + b.declaration.law.nstates

    def output(t, xl, xa, sig, dx, u):
        sig[a:z] = xl[start:start + b.noutputs]

    return _Scalar(output, None, _getter(b.inputs))


def _flat(result, name, what, expected):
    values = np.asarray(result, dtype=float).reshape(-1)
    if values.size != expected:
        raise _wrong_size(name, what, values.size, expected)
    return values.tolist()


def _plain(b, p):
    updfcn, outfcn = python_control_functions(b.system)
    a, z, ny = b.outputs.start, b.outputs.stop, b.noutputs
    c, d, nx, name = b.states.start, b.states.stop, b.nstates, b.name
    get = _getter(b.inputs)
    if outfcn is None:
        def output(t, xl, xa, sig, dx, u):
            sig[a:z] = xl[c:c + ny]
    else:
        def output(t, xl, xa, sig, dx, u):
            sig[a:z] = _flat(outfcn(t, xa[c:d], np.array(u, dtype=float),
                                    p), name, 'outputs', ny)

    def update(t, xl, xa, sig, dx):
        dx[c:d] = _flat(updfcn(t, xa[c:d], np.array(get(sig), dtype=float),
                               p), name, 'derivatives', nx)

    return _Scalar(output, update if nx else None, get)


def _cycle(diagram, stage, members):
    """A cycle stage: python-control's sweeps over its blocks."""
    resets = [(diagram.blocks[i].outputs, [0.0] * diagram.blocks[i].noutputs)
              for i in stage.blocks]
    sweeps = diagram.sweeps

    def step(t, xl, xa, sig, dx):
        for where, zeros in resets:
            sig[where] = zeros
        inputs = [m.get(sig) for m in members]
        for _ in range(sweeps):
            for m, u in zip(members, inputs, strict=True):
                m.output(t, xl, xa, sig, dx, u)
            new = [m.get(sig) for m in members]
            if new == inputs:
                return
            inputs = new
        raise unsettled(diagram, stage, t, inputs)

    return step


def _single(member, zeros, feedthrough):
    output, get = member.output, member.get
    if feedthrough:
        def step(t, xl, xa, sig, dx):
            output(t, xl, xa, sig, dx, get(sig))
    else:
        def step(t, xl, xa, sig, dx):
            output(t, xl, xa, sig, dx, zeros)
    return step


def scalar_rhs(diagram, input_at, params):
    """The loop's right-hand side ``f(t, x) -> ndarray`` on Python floats.

    Parameters
    ----------
    diagram : Diagram
    input_at : callable
        ``input_at(t)`` -> list of the loop's inputs at t.
    params : list
        Per block, its kernel's packed scalars or its parameter dict
        (`params.packed`).
    """
    f, _ = _evaluation(diagram, input_at, params, every_stage=False)
    return f


def scalar_signals(diagram, input_at, params):
    """The loop's signals ``g(t, x) -> list`` (every block's outputs, the
    loop inputs), all stages evaluated: what a sampled block reads at a
    sample instant."""
    _, g = _evaluation(diagram, input_at, params, every_stage=True)
    return g


_MEMBERS = {'kernel': _kernel, 'linear': lambda b, p: _linear(b),
            'plain': _plain, 'sampled': lambda b, p: _sampled(b)}


def _evaluation(diagram, input_at, params, every_stage):
    """``(f, g)``: the right-hand side and the signals (see above)."""
    kinds = [kind(b) for b in diagram.blocks]
    members = [_MEMBERS[kinds[b.index]](b, p)
               for b, p in zip(diagram.blocks, params, strict=True)]
    steps = []
    for stage in diagram.stages:
        if not every_stage and not any(
                evaluated(diagram, diagram.blocks[i], kinds)
                for i in stage.blocks):
            continue
        if stage.cycle:
            steps.append(_cycle(diagram, stage,
                                [members[i] for i in stage.blocks]))
        else:
            b = diagram.blocks[stage.blocks[0]]
            steps.append(_single(members[b.index], (0.0,) * b.ninputs,
                                 b.feedthrough))
    outputs = list(steps)
    steps += [m.update for m in members if m.update is not None]
    n, nsig = diagram.nstates, diagram.nsignals
    arrays = any(k not in ('kernel', 'sampled') for k in kinds)
    sig, dx = [0.0] * nsig, [0.0] * n
    inputs = diagram.inputs

    def f(t, x):
        xl = x.tolist()
        xa = np.array(x, dtype=float) if arrays else None
        sig[inputs] = input_at(t)
        for step in steps:
            step(t, xl, xa, sig, dx)
        return np.array(dx)

    def g(t, x):
        xl = x.tolist()
        xa = np.array(x, dtype=float) if arrays else None
        sig[inputs] = input_at(t)
        for step in outputs:
            step(t, xl, xa, sig, dx)
        return list(sig)

    return f, g
