"""Parameter names across blocks: clashes refused, prefixes as the way out.

python-control gives every block of an interconnect one flat parameter
namespace: `control.interconnect` merges the blocks' ``params`` (the last
block wins a shared name) and an override given at simulation time reaches
every block that has the name.  Two blocks that both call a gain ``kp``
therefore silently run with the same value.  `check_parameter_clashes`
refuses such a pair unless both blocks declare the name shared (`Block`'s
``shared``: the same quantity on purpose, such as the observer gains
``k1, k2`` of the filters and the adaptive law), and then requires equal
values; `prefixed` renames a block's parameters so that they cannot clash
(the way out each refusal names: prefix your own block).  Two blocks of
one interconnect with the same name are refused first
(`check_block_names`): python-control tells blocks apart by name.
"""

import warnings

import control as ct
import numpy as np

from .protocol import Block, declaration

__all__ = ['ParameterClashError', 'ParameterCaseWarning', 'BlockNameError',
           'check_parameter_clashes', 'check_block_names', 'leaf_blocks',
           'parameter_names', 'own_params', 'prefixed', 'same_value']


def _way_out(names, fixed):
    """How to rename: prefix the user's own block (the one of `names` not
    in `fixed`, the blocks the loop builders make), the one the user can
    change."""
    own = [name for name in names if name not in fixed]
    which = (f"your own block '{own[0]}'" if len(own) == 1 and fixed
             else "your own block of the two")
    return (f"prefix the parameters of {which}: blocks.prefixed("
            "your_block, 'my_') renames them 'my_<name>', the names params= "
            "then addresses")


class ParameterClashError(ValueError):
    """Two blocks of a loop have a parameter of the same name.

    The message names both and the way out: prefix the parameters of your
    own block (`prefixed`), or declare the name shared.

    Attributes
    ----------
    parameter : str
        The name.
    blocks : tuple of str
        The names of the two blocks.
    """

    def __init__(self, parameter, first, second, detail, fixed=()):
        self.parameter, self.blocks = parameter, (first, second)
        self.detail, self.fixed = detail, tuple(fixed)
        super().__init__(
            f"parameter {parameter!r} is in both block '{first}' and block "
            f"'{second}' {detail}; python-control keeps one value for both "
            f"(its parameters share one namespace). To tell them apart, "
            f"{_way_out(self.blocks, self.fixed)}; or, if they are the "
            "same quantity on purpose, declare it shared in both "
            "(blocks.Block(..., shared=[...])) with equal values")

    def __reduce__(self):           # pickled back from worker processes
        return type(self), (self.parameter, *self.blocks, self.detail,
                            self.fixed)


class ParameterCaseWarning(UserWarning):
    """Two parameters of a loop whose names differ only in case.

    Both are legal and distinct (python-control's names are case
    sensitive), but an override of one after a one-letter slip
    (``Kp`` for ``kp``) retunes the other loop; `check_parameter_clashes`
    warns so that the names can be told apart (`prefixed`).

    Attributes
    ----------
    parameters : tuple of str
        The names, sorted.
    blocks : tuple of str
        The block that holds each, in the same order.
    """

    def __init__(self, parameters, blocks, fixed=()):
        self.parameters, self.blocks = tuple(parameters), tuple(blocks)
        self.fixed = tuple(fixed)
        held = ', '.join(f"{name!r} (block '{block}')"
                         for name, block in zip(parameters, blocks,
                                                strict=True))
        super().__init__(
            f"parameters {held} differ only in case: an override meant for "
            f"one and typed with the other's case retunes the wrong block; "
            f"to tell them apart, {_way_out(self.blocks, self.fixed)}")

    def __reduce__(self):
        return type(self), (self.parameters, self.blocks, self.fixed)


class BlockNameError(ValueError):
    """Two blocks of one interconnect with the same name (or one block
    given twice): python-control tells a loop's blocks apart by name.

    Attributes
    ----------
    name : str
        The name.
    count : int
        How many blocks have it.
    """

    def __init__(self, name, count, same):
        self.name, self.count, self.same = name, count, same
        if same:
            message = (f"block '{name}' is given {count} times (the same "
                       "system): give it once")
        else:
            message = (
                f"{count} blocks are named '{name}': python-control tells "
                f"a loop's blocks apart by name (their signals are "
                f"'{name}.<signal>'), so give each a name of its own, e.g. "
                f"blocks.Block(..., name='{name}_2'), ct.ss(..., "
                f"name='{name}_2') or block.copy(name='{name}_2')")
        super().__init__(message)

    def __reduce__(self):
        return type(self), (self.name, self.count, self.same)


def check_block_names(systems):
    """Refuse two blocks of the same name in one interconnect.

    Parameters
    ----------
    systems : InterconnectedSystem or sequence of systems
        A loop or the blocks about to be interconnected; nested
        interconnects are checked each on its own (a name is a block's
        within its interconnect).

    Raises
    ------
    BlockNameError
        Naming the name once, and the way out.
    """
    if isinstance(systems, ct.InterconnectedSystem):
        systems = systems.syslist
    systems = list(systems)
    named = {}
    for sys in systems:
        named.setdefault(sys.name, []).append(sys)
    for name, found in named.items():
        if len(found) > 1:
            raise BlockNameError(name, len(found), all(
                sys is found[0] for sys in found))
    for sys in systems:
        if isinstance(sys, ct.InterconnectedSystem):
            check_block_names(sys)


def leaf_blocks(systems):
    """The blocks of `systems`, nested interconnects opened up, in order."""
    leaves = []
    for sys in systems:
        if isinstance(sys, ct.InterconnectedSystem):
            leaves += leaf_blocks(sys.syslist)
        else:
            leaves.append(sys)
    return leaves


def own_params(system):
    """A block's parameters: none for a linear system without ``params``.

    A `control.TransferFunction` (an input-output system that is not a
    `control.NonlinearIOSystem`, as a `control.StateSpace` is) has no
    ``params`` attribute: its coefficients are fixed, so it has no
    parameters to clash or to override.
    """
    return system.params if isinstance(system, ct.NonlinearIOSystem) \
        else {}


def parameter_names(system):
    """Every parameter name of a block or loop (nested ones included)."""
    if not isinstance(system, ct.InterconnectedSystem):
        return set(own_params(system))
    names = set(system.params)
    for sys in leaf_blocks(system.syslist):
        names |= set(own_params(sys))
    return names


def same_value(a, b):
    """True where two parameter values are equal (arrays element-wise;
    values that are no numbers by ``==``)."""
    try:
        return bool(np.array_equal(np.asarray(a, dtype=float),
                                   np.asarray(b, dtype=float)))
    except (TypeError, ValueError):
        return a == b


def check_parameter_clashes(systems, fixed=()):
    """Refuse a parameter name that two blocks have but do not share.

    Parameters
    ----------
    systems : InterconnectedSystem or sequence of systems
        A loop (its blocks are checked, nested interconnects opened up) or
        the blocks about to be interconnected.
    fixed : iterable of str, optional
        Names of the blocks whose parameters the user does not name (the
        plant and reference model that the loop builders make): a clash's
        hint then says to prefix the other block, the user's own.

    Raises
    ------
    BlockNameError
        For two blocks of one interconnect with the same name
        (`check_block_names`), named once.
    ParameterClashError
        Naming the parameter and both blocks, when two blocks have a
        parameter of the same name that not both declare shared, or that
        both share with different values.

    Warns
    -----
    ParameterCaseWarning
        When two parameter names differ only in case (``Kp`` and ``kp``),
        naming both and their blocks.
    """
    if isinstance(systems, ct.InterconnectedSystem):
        systems = systems.syslist
    check_block_names(systems)
    fixed = frozenset(fixed)
    holders = {}
    for sys in leaf_blocks(systems):
        for name in own_params(sys):
            holders.setdefault(name, []).append(sys)
    for name, owners in holders.items():
        first = owners[0]
        for other in owners[1:]:
            if not (name in declaration(first).shared
                    and name in declaration(other).shared):
                unshared = [b.name for b in (first, other)
                            if name not in declaration(b).shared]
                raise ParameterClashError(
                    name, first.name, other.name,
                    f"and not declared shared by {' and '.join(unshared)}",
                    fixed)
            if not same_value(first.params[name], other.params[name]):
                raise ParameterClashError(
                    name, first.name, other.name,
                    f"with different values ({first.params[name]!r} and "
                    f"{other.params[name]!r}), though shared", fixed)
    _warn_case(holders, fixed)


def _warn_case(holders, fixed):
    """`ParameterCaseWarning` for names that differ only in case."""
    spellings = {}
    for name in holders:
        spellings.setdefault(name.casefold(), []).append(name)
    for names in spellings.values():
        if len(names) > 1:
            names = sorted(names)
            warnings.warn(ParameterCaseWarning(
                names, [holders[name][0].name for name in names], fixed),
                stacklevel=3)


def _renaming(function, back):
    """`function` of ``(t, x, u, params)`` reading renamed parameters."""
    if function is None:
        return None

    def renamed(t, x, u, params):
        original = dict(params)
        for new, old in back.items():
            if new in params:
                original[old] = params[new]
        return function(t, x, u, original)

    return renamed


def prefixed(block, prefix, names=None):
    """A copy of `block` whose parameter names carry `prefix`.

    The way out of a `ParameterClashError`: a user's controller with a
    gain ``kp`` next to the PI current loop's ``kp`` becomes, with
    ``prefixed(controller, 'ctrl_')``, a block with ``ctrl_kp``, which an
    override at simulation time addresses by that name.

    Parameters
    ----------
    block : NonlinearIOSystem
        A `Block` or a plain python-control block.
    prefix : str
        Put before each renamed parameter's name.
    names : iterable of str, optional
        The parameters to rename (all of the block's by default).

    Returns
    -------
    NonlinearIOSystem
        The same equations, signals and name; a `Block` stays a `Block`
        with its declarations (renamed parameters are no longer shared).
    """
    if not isinstance(prefix, str) or not prefix:
        raise ValueError(f"prefix must be a non-empty string, got "
                         f"{prefix!r}")
    names = list(block.params) if names is None else list(names)
    unknown = sorted(set(names) - set(block.params))
    if unknown:
        raise ValueError(f"block '{block.name}' has no parameters "
                         f"{unknown}; it has {sorted(block.params)}")
    forward = {name: prefix + name for name in names}
    params = {forward.get(k, k): v for k, v in block.params.items()}
    signals = dict(inputs=list(block.input_labels),
                   outputs=list(block.output_labels),
                   states=list(block.state_labels) or None,
                   name=block.name)
    back = {new: old for old, new in forward.items()}
    updfcn = _renaming(block.updfcn if block.nstates else None, back)
    outfcn = _renaming(block.outfcn, back)
    if isinstance(block, Block):
        own = block.declaration
        common = dict(
            params=params, feedthrough={
                out: [block.input_labels[k] for k in np.flatnonzero(row)]
                for out, row in zip(block.output_labels, own.feedthrough,
                                    strict=True)},
            rules={forward.get(k, k): r for k, r in own.rules.items()},
            state_bounds=own.state_bounds, shared=own.shared - set(names),
            construction=own.construction, causes=own.causes,
            vectorized=own.vectorized, **signals)
        if own.kernel is None:
            return Block(None, updfcn, outfcn, **common)
        return Block(own.kernel, kernel_params={
            k: forward.get(b, b) for k, b in zip(
                own.kernel.params, own.kernel_params, strict=True)},
            **common)
    if isinstance(block, ct.InterconnectedSystem | ct.StateSpace):
        raise TypeError(f"block '{block.name}' is a {type(block).__name__}: "
                        "prefix the parameters of its own blocks instead")
    return ct.nlsys(updfcn, outfcn, params=params, **signals)
