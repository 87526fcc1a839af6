"""Source text of a loop's sampled blocks, for its generated module.

Between samples a sampled block's outputs are its held states and its
states stand still (`held_lines`).  At a sample instant the module's
``discrete(t, x, buffer, due)`` does what the numpy path's
`systems.simulation.numpy_path.hybrid.Samples` does, in compiled code
(`discrete_lines`): every block due gives its outputs, in the order of
`systems.simulation.diagram.sampling` (the signals evaluated anew before
a block whose outputs read its inputs), then each computes its next
state, and with a delay the outputs it applies at its next sample, from
the signals as they then are.  A law calls the block's own kernel
functions (`blocks.discrete`): a discrete kernel's ``update`` is the
next state, Euler's is ``x + period * update``, a linear law's entries
are packed parameters.
"""

from blocks.discrete import EulerLaw, LinearLaw
from systems.simulation.compiled.expressions import (
    expression,
    kernel_call,
    returns_of,
    unpacked,
)

__all__ = ['held_lines', 'discrete_lines']


def held_lines(block, names, lines, updates):
    """A sampled block between samples: outputs held, no derivative."""
    start = block.states.start + block.declaration.law.nstates
    lines.append(f"# block {block.index}: '{block.name}' (sampled)")
    lines += [f"{s} = x[{start + j}]"
              for j, s in enumerate(names[block.outputs])]
    updates += [f"dx[{k}] = 0.0" for k in range(block.states.start,
                                                 block.states.stop)]


class _Parts:
    """Where one sampled block's pieces live in the generated code."""

    def __init__(self, plan, sampled, names):
        b = sampled.block
        self.block, self.law = b, sampled.law
        start, nlaw, ny = b.states.start, sampled.nlaw, b.noutputs
        self.own = [f"x[{k}]" for k in range(start, start + nlaw)]
        self.held = [f"x[{k}]" for k in range(start + nlaw,
                                               start + nlaw + ny)]
        self.waiting = [f"x[{k}]" for k in range(start + nlaw + ny,
                                                  start + nlaw + 2 * ny)] \
            if sampled.sampling.delay else []
        self.inputs = [expression(terms, names)
                       for terms in b.inputs.terms]
        offset = plan.offsets[b.index]
        self.p = [f"p[{offset + k}]" for k in range(self.law.npacked)]

    def outputs(self, plan):
        """Source text of the outputs at the sample, a tuple."""
        law, b = self.law, self.block
        if isinstance(law, LinearLaw):
            return _linear(law, self.p, self.own, self.inputs, 'C', 'D')
        kernel = law.kernel
        P = self.p[:-1] if isinstance(law, EulerLaw) else self.p
        returns = returns_of('output', b.noutputs, len(self.own), 'states')
        if kernel.output_and_update is not None:
            return kernel_call(plan, b, 'output_and_update', [
                *self.own, *self.inputs, *P], returns_of(
                    'output_and_update', b.noutputs, len(self.own),
                    'states')) + '[0]'
        if kernel.output is None:
            return _tuple(self.own[:b.noutputs])
        return kernel_call(plan, b, 'output', [
            *self.own, *(self.inputs if kernel.feedthrough else ()), *P],
            returns)

    def next_state(self, plan):
        """``(lines, text)``: lines that come first, and the source text
        of the next state, a tuple."""
        law, b = self.law, self.block
        if isinstance(law, LinearLaw):
            return [], _linear(law, self.p, self.own, self.inputs, 'A', 'B')
        kernel = law.kernel
        euler = isinstance(law, EulerLaw)
        P = self.p[:-1] if euler else self.p
        both = kernel.output_and_update is not None
        role = 'output_and_update' if both else 'update'
        call = kernel_call(plan, b, role, [*self.own, *self.inputs, *P],
                           returns_of(role, b.noutputs, len(self.own),
                                      'derivatives' if euler else 'states'))
        value = call + ('[1]' if both else '')
        if not euler:
            return [], value
        rate = f"r{b.index}"
        return [f"{rate} = {value}"], _tuple([
            f"{x} + {self.p[-1]} * {rate}[{k}]"
            for k, x in enumerate(self.own)])


def _tuple(items):
    return f"({', '.join(items)}{',' if len(items) == 1 else ''})"


def _linear(law, p, states, inputs, first, second):
    """``first @ x + second @ u`` of a linear law, from its packed
    entries (A, B, C, D row by row)."""
    n = law.A.shape[0]
    m, q = law.B.shape[1], law.C.shape[0]
    start = {'A': 0, 'B': n * n, 'C': n * n + n * m,
             'D': n * n + n * m + q * n}
    rows = n if first == 'A' else q
    items = []
    for r in range(rows):
        terms = [f"{p[start[first] + r * n + c]} * {states[c]}"
                 for c in range(n)]
        terms += [f"{p[start[second] + r * m + c]} * {inputs[c]}"
                  for c in range(m)]
        items.append(' + '.join(terms) or '0.0')
    return _tuple(items)


def discrete_lines(plan, order, names):
    """The body of ``discrete(t, x, buffer, due)`` (see the module notes).

    `order` are the loop's sampled blocks in their order
    (`systems.simulation.diagram.sampling`), `names` the signals as
    ``s[k]`` of the signal array ``s`` that ``signals`` fills.
    """
    if not order:       # a continuous loop: no sample instant, and no
        return ['pass']  # `signals` to compile (a second body as large)
    parts = [_Parts(plan, sampled, names) for sampled in order]
    lines = ['fresh = False']
    for j, part in enumerate(parts):
        body = []
        if part.waiting:
            body += [f"{h} = {w}" for h, w in zip(part.held, part.waiting,
                                                  strict=True)]
        else:
            if part.law.feedthrough:
                body += ["if not fresh:", "    signals(t, x, p, u, s)",
                         "    fresh = True"]
            body.append(unpacked([f"y{j}_{k}" for k in
                                  range(len(part.held))],
                                 part.outputs(plan)))
            body += [f"{h} = y{j}_{k}" for k, h in enumerate(part.held)]
        body.append("fresh = False")
        lines += [f"if due[{j}]:  # '{part.block.name}' gives its outputs",
                  *(f"    {line}" for line in body)]
    lines.append("signals(t, x, p, u, s)")
    for j, part in enumerate(parts):
        body = []
        if part.waiting:
            body.append(unpacked([f"w{j}_{k}" for k in
                                  range(len(part.waiting))],
                                 part.outputs(plan)))
        if part.own:
            first, step = part.next_state(plan)
            body += first
            body.append(unpacked([f"n{j}_{k}" for k in
                                  range(len(part.own))], step))
            body += [f"{x} = n{j}_{k}" for k, x in enumerate(part.own)]
        body += [f"{w} = w{j}_{k}" for k, w in enumerate(part.waiting)]
        lines += [f"if due[{j}]:  # '{part.block.name}' steps",
                  *(f"    {line}" for line in body or ['pass'])]
    return lines
