"""The diagram of an interconnected loop: blocks, signals, evaluation order.

`Diagram.of` reads a python-control interconnect (its blocks, connection,
input and output maps: the interconnect stays the one description of the
diagram) together with what each block declares about its direct
feedthrough (`blocks.declaration`), and derives once the order in which
one evaluation of each block per right-hand side gives python-control's
signals.  Nothing is read from a block's code.

Signals
-------
All signals of the loop at an instant form one vector ``sig``::

    sig = [outputs of every block, in block order | loop inputs | 0]

(the block outputs in python-control's own order, ``loop.output_offset``;
the final zero feeds unconnected block inputs, as python-control's
zero-filled signal list does).  A block's inputs and the loop's outputs
are rows of a `Gather` applied to ``sig``.

The evaluation order itself is derived in `order`.
"""

from dataclasses import dataclass
from typing import NamedTuple

import control as ct
import numpy as np

from blocks import declaration
from systems.errors import RouteNotApplicableError
from systems.simulation.diagram.order import Stage, needed, stages

__all__ = ['Diagram', 'BlockSlice', 'Stage', 'Gather',
           'feedthrough_cycles', 'python_control_functions']



class Gather(NamedTuple):
    """Rows ``matrix @ sig`` of the signal vector.

    Attributes
    ----------
    matrix : ndarray of shape (m, nsignals)
        The rows: python-control's connection gains (a row of zeros but a
        1 at the zero signal where nothing is connected).
    picks : tuple of int or None
        Where every row takes one signal with gain 1, that signal's index
        for each row; None where some row sums or scales signals.
    terms : tuple of tuple
        Each row's nonzero entries as ``(signal index, gain)`` pairs.
    index : ndarray of int or None
        `picks` as an index array (to gather over columns).
    """

    matrix: np.ndarray
    picks: tuple
    terms: tuple
    index: np.ndarray

    @classmethod
    def of(cls, rows, zero):
        """The gather of `rows` (m, nsignals); `zero` is the zero signal."""
        rows = np.array(rows, dtype=float)
        empty = ~np.any(rows != 0, axis=1)
        rows[empty, zero] = 1.0
        nonzero = rows != 0
        picks = None
        if np.all(nonzero.sum(axis=1) == 1) and np.all(rows[nonzero] == 1):
            picks = tuple(int(k) for k in nonzero.argmax(axis=1))
        terms = tuple(tuple((int(k), float(row[k]))
                            for k in np.flatnonzero(row)) for row in rows)
        return cls(rows, picks, terms,
                   None if picks is None else np.array(picks, dtype=int))

    def indices(self):
        """Signal indices each row reads (all of them, over the rows)."""
        return sorted({k for row in self.terms for k, _ in row})


@dataclass(frozen=True)
class BlockSlice:
    """One block of the loop and where its signals live.

    Attributes
    ----------
    index : int
        Position in ``loop.syslist``.
    name : str
        The block's system name.
    system : NonlinearIOSystem
        The block itself.
    declaration : blocks.Declaration
        What it declares (or the conservative reading of a plain block).
    states : slice
        Its states in the loop's state vector.
    outputs : slice
        Its outputs in the signal vector.
    inputs : Gather
        Its inputs from the signal vector.
    feedthrough : bool
        Whether some output reads some input (the declaration's matrix).
    reads : tuple of int
        Indices of the blocks whose outputs its inputs read.
    """

    index: int
    name: str
    system: object
    declaration: object
    states: slice
    outputs: slice
    inputs: Gather
    feedthrough: bool
    reads: tuple

    @property
    def nstates(self):
        return self.states.stop - self.states.start

    @property
    def noutputs(self):
        return self.outputs.stop - self.outputs.start

    @property
    def ninputs(self):
        return self.inputs.matrix.shape[0]


@dataclass(frozen=True)
class Diagram:
    """The analysis of a loop's diagram that the numpy path evaluates.

    Built once per loop by `Diagram.of`; it holds the loop's blocks but
    not the loop, and everything a generated right-hand side needs.  One
    right-hand side at time ``t`` and state ``x`` (copied first: blocks
    may write into their own states) is:

    1. ``sig = 0``, then the loop inputs at ``sig[inputs]``;
    2. for each stage of `stages`, in order, the outputs of its blocks
       into ``sig[block.outputs]``, from ``x[block.states]`` and the
       block's inputs ``block.inputs`` gathered from ``sig`` (a block
       without feedthrough gets zero inputs: its outputs read none); a
       cycle stage repeats python-control's sweep: gather the inputs of
       all its blocks, evaluate all their outputs from them, until the
       gathered inputs equal the previous ones exactly, at most `sweeps`
       times (otherwise: an algebraic loop, or signals that are not
       finite);
    3. each block with states, its derivative from ``x[block.states]``
       and its (now final) inputs.

    A stage may be skipped where no block of it is `needed` and none has
    a side effect python-control would show (see `evaluate.evaluated`).
    A block's kernel (``block.declaration.kernel``) gives its functions;
    a fused ``output_and_update`` gives outputs and derivative in one call
    where the block has feedthrough (its stage comes after its inputs);
    without feedthrough, its outputs in its stage (from zeros) and its
    derivative in step 3.  The loop's outputs are ``outputs`` of ``sig``.

    Attributes
    ----------
    name : str
        The loop's name.
    blocks : tuple of BlockSlice
        In the interconnect's order.
    stages : tuple of Stage
        The evaluation order of the blocks' outputs.
    needed : tuple of bool
        Per block: whether a right-hand side needs its outputs (an update
        reads them, directly or through blocks with feedthrough).
    nstates, ninputs, noutputs : int
        The loop's sizes.
    nsignals : int
        Length of the signal vector.
    inputs : slice
        The loop inputs in the signal vector.
    zero : int
        Index of the zero signal.
    outputs : Gather
        The loop's outputs from the signal vector.
    sweeps : int
        Most fixed-point sweeps of a cycle stage: python-control's
        ``len(syslist) + 1``.
    """

    name: str
    blocks: tuple
    stages: tuple
    needed: tuple
    nstates: int
    ninputs: int
    noutputs: int
    nsignals: int
    inputs: slice
    zero: int
    outputs: Gather
    sweeps: int

    @property
    def order(self):
        """Block names in the order their outputs are evaluated."""
        return [self.blocks[i].name for stage in self.stages
                for i in stage.blocks]

    @property
    def cycles(self):
        """Block names of each cycle stage."""
        return [[self.blocks[i].name for i in stage.blocks]
                for stage in self.stages if stage.cycle]

    @classmethod
    def of(cls, loop):
        """The diagram of `loop`; `RouteNotApplicableError` where none
        applies."""
        _check_loop(loop)
        for sys in loop.syslist:
            _check_block(sys)
        slices = _slices(loop)
        ny, nu = loop.connect_map.shape[1], loop.ninputs
        nsig, zero = ny + nu + 1, ny + nu
        if sum(b.nstates for b in slices) != loop.nstates:
            raise RouteNotApplicableError(
                "the blocks' states do not add up to the loop's")
        direct = np.zeros((loop.noutputs, nsig))
        direct[:, :ny] = loop.output_map[:, :ny]
        outputs = Gather.of(
            direct + loop.output_map[:, ny:] @ _wiring(loop), zero)
        return cls(name=loop.name, blocks=tuple(slices),
                   stages=tuple(stages(slices)),
                   needed=tuple(needed(slices)), nstates=loop.nstates,
                   ninputs=nu, noutputs=loop.noutputs, nsignals=nsig,
                   inputs=slice(ny, ny + nu), zero=zero, outputs=outputs,
                   sweeps=len(slices) + 1)


def _wiring(loop):
    """Block inputs from ``sig``: ``[connect_map, input_map, 0]``."""
    return np.hstack([loop.connect_map, loop.input_map,
                      np.zeros((loop.connect_map.shape[0], 1))])


def _slices(loop):
    """Each block's `BlockSlice`, from the interconnect's maps."""
    ny, nu = loop.connect_map.shape[1], loop.ninputs
    zero = ny + nu
    wiring = _wiring(loop)
    owner = np.empty(ny, dtype=int)
    for index, sys in enumerate(loop.syslist):
        start = loop.output_offset[index]
        owner[start:start + sys.noutputs] = index
    slices = []
    for index, sys in enumerate(loop.syslist):
        xa, ua = loop.state_offset[index], loop.input_offset[index]
        ya = loop.output_offset[index]
        gather = Gather.of(wiring[ua:ua + sys.ninputs], zero)
        reads = sorted({int(owner[k]) for k in gather.indices() if k < ny})
        own = declaration(sys)
        slices.append(BlockSlice(
            index=index, name=sys.name, system=sys, declaration=own,
            states=slice(xa, xa + sys.nstates),
            outputs=slice(ya, ya + sys.noutputs), inputs=gather,
            feedthrough=bool(own.feedthrough.any()), reads=tuple(reads)))
    return slices


def _check_loop(loop):
    if not isinstance(loop, ct.InterconnectedSystem):
        raise RouteNotApplicableError(f"{type(loop).__name__} is not an "
                                 "InterconnectedSystem made by "
                                 "ct.interconnect")
    if not loop.isctime(strict=False) or loop.isdtime(strict=True):
        raise RouteNotApplicableError(f"loop '{loop.name}' is discrete time")


def _check_block(sys):
    if not isinstance(sys, ct.NonlinearIOSystem):
        raise RouteNotApplicableError(
            f"block '{sys.name}' is a {type(sys).__name__}, not a "
            "python-control NonlinearIOSystem")
    if not sys.isctime(strict=False) or sys.isdtime(strict=True):
        raise RouteNotApplicableError(f"block '{sys.name}' is discrete time")
    if isinstance(sys, ct.InterconnectedSystem | ct.StateSpace):
        return      # evaluated by their own _rhs/_out, or A, B, C, D
    for method in ('_rhs', '_out'):
        if getattr(type(sys), method) is not getattr(ct.NonlinearIOSystem,
                                                     method):
            raise RouteNotApplicableError(
                f"block '{sys.name}' ({type(sys).__name__}) overrides "
                f"{method}: its equations are not its updfcn/outfcn")


def feedthrough_cycles(loop):
    """The cycles of direct feedthrough in a loop, by block name.

    Read at the level of signals from the loop's structure and its
    blocks' declarations (`blocks.declaration`, per output and input: for
    a plain python-control block, any output function reads every input):
    a cycle is a set of outputs each of which reaches the others at once,
    through inputs that the declarations let reach outputs.  Only such a
    cycle can keep python-control's fixed-point sweeps from settling (an
    algebraic loop); without one, its "algebraic loop detected" means a
    signal that is not finite.  The numpy path sweeps every block-level
    cycle (`Diagram.cycles`), which includes these.

    Parameters
    ----------
    loop : InterconnectedSystem

    Returns
    -------
    list of list of str
        The names of the blocks of each cycle, in the loop's block order;
        empty for a loop without one (or a system that is not an
        interconnect).
    """
    if not isinstance(loop, ct.InterconnectedSystem):
        return []
    slices = _slices(loop)
    ny = loop.connect_map.shape[1]
    owner = np.empty(ny, dtype=int)
    reach = np.zeros((ny, ny), dtype=bool)  # reach[p, q]: q feeds p at once
    for b in slices:
        owner[b.outputs] = b.index
        rows = (b.inputs.matrix[:, :ny] != 0).astype(int)
        reach[b.outputs] = b.declaration.feedthrough.astype(int) @ rows > 0
    while True:
        wider = reach | (reach.astype(int) @ reach.astype(int) > 0)
        if np.array_equal(wider, reach):
            break
        reach = wider
    cycles, seen = [], set()
    for p in np.flatnonzero(np.diag(reach)):
        if p not in seen:
            members = np.flatnonzero(reach[p] & reach[:, p])
            seen.update(members.tolist())
            cycles.append([slices[i].name
                           for i in sorted(set(owner[members].tolist()))])
    return cycles


def python_control_functions(sys):
    """``(updfcn, outfcn)`` as python-control evaluates a plain block.

    ``outfcn`` is None where the outputs are the states.  A nested
    interconnect is evaluated by its own sweeps, with its parameters
    updated as python-control updates them.
    """
    if isinstance(sys, ct.InterconnectedSystem):
        def updfcn(t, x, u, params):
            sys._update_params(params)
            return sys._rhs(t, x, u)

        def outfcn(t, x, u, params):
            sys._update_params(params)
            return sys._out(t, x, u)

        return updfcn, outfcn
    return sys.updfcn, sys.outfcn
