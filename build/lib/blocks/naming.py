"""Parameter names across blocks: clashes refused, prefixes as the way out.

python-control gives every block of an interconnect one flat parameter
namespace: `control.interconnect` merges the blocks' ``params`` (the last
block wins a shared name) and an override given at simulation time reaches
every block that has the name.  Two blocks that both call a gain ``kp``
therefore silently run with the same value.  `check_parameter_clashes`
refuses such a pair unless both blocks declare the name shared (`Block`'s
``shared``: the same quantity on purpose, such as the observer gains
``k1, k2`` of the filters and the adaptive law), and then requires equal
values; `prefixed` renames a block's parameters so that they cannot clash.
"""

import warnings

import control as ct
import numpy as np

from .protocol import Block, declaration

__all__ = ['ParameterClashError', 'ParameterCaseWarning',
           'check_parameter_clashes', 'leaf_blocks', 'parameter_names',
           'own_params', 'prefixed']


class ParameterClashError(ValueError):
    """Two blocks of a loop have a parameter of the same name.

    Attributes
    ----------
    parameter : str
        The name.
    blocks : tuple of str
        The names of the two blocks.
    """

    def __init__(self, parameter, first, second, detail):
        self.parameter, self.blocks = parameter, (first, second)
        super().__init__(
            f"parameter {parameter!r} is in both block '{first}' and block "
            f"'{second}' {detail}; python-control keeps one value for both "
            f"(its parameters share one namespace). Rename one, e.g. "
            f"blocks.prefixed(block, '{second}_'), or, if they are the same "
            "quantity on purpose, declare it shared in both "
            "(blocks.Block(..., shared=[...])) with equal values")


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

    def __init__(self, parameters, blocks):
        self.parameters, self.blocks = tuple(parameters), tuple(blocks)
        held = ', '.join(f"{name!r} (block '{block}')"
                         for name, block in zip(parameters, blocks,
                                                strict=True))
        super().__init__(
            f"parameters {held} differ only in case: an override meant for "
            f"one and typed with the other's case retunes the wrong block; "
            f"rename one, e.g. blocks.prefixed(block, '{blocks[0]}_')")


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


def _equal(a, b):
    try:
        return bool(np.array_equal(np.asarray(a, dtype=float),
                                   np.asarray(b, dtype=float)))
    except (TypeError, ValueError):
        return a == b


def check_parameter_clashes(systems):
    """Refuse a parameter name that two blocks have but do not share.

    Parameters
    ----------
    systems : InterconnectedSystem or sequence of systems
        A loop (its blocks are checked, nested interconnects opened up) or
        the blocks about to be interconnected.

    Raises
    ------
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
                    f"and not declared shared by {' and '.join(unshared)}")
            if not _equal(first.params[name], other.params[name]):
                raise ParameterClashError(
                    name, first.name, other.name,
                    f"with different values ({first.params[name]!r} and "
                    f"{other.params[name]!r}), though shared")
    _warn_case(holders)


def _warn_case(holders):
    """`ParameterCaseWarning` for names that differ only in case."""
    spellings = {}
    for name in holders:
        spellings.setdefault(name.casefold(), []).append(name)
    for names in spellings.values():
        if len(names) > 1:
            names = sorted(names)
            warnings.warn(ParameterCaseWarning(
                names, [holders[name][0].name for name in names]),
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
