"""The block protocol: what a block declares about itself.

A simulation needs to know more about a block than python-control
records: which of its outputs read which of its inputs (direct
feedthrough; it decides the order in which a diagram can be evaluated),
which values its parameters may take, past which magnitude its states are
meaningless, which parameter names it shares with other blocks on
purpose, and, for the compiled path, its equations in a form numba
compiles.  `Block` is a `control.NonlinearIOSystem` that carries these as
one `Declaration`; python-control uses it unchanged.

For any other python-control system `declaration` gives the conservative
reading, as Drake's systems framework does for an undeclared port:
nothing is guessed from a function's code.  A block without an output
function (outputs = states) has no feedthrough; a linear block has it
where its ``D`` is nonzero; every other output function is taken to read
every input.

A block's equations, its `Kernel`, are described in `blocks.kernel`.
"""

import inspect
from collections.abc import Mapping
from dataclasses import dataclass, field

import control as ct
import numpy as np

from .checks import check_any
from .discrete import DiscreteKernelLaw, PlainLaw, Sampling, sampling
from .identity import check_kernel as check_identity
from .kernel import Kernel, entries, returned

__all__ = ['Block', 'Declaration', 'declaration', 'SampledBlockError']


class SampledBlockError(RuntimeError):
    """A sampled block's continuous-time derivative was asked for.

    python-control integrates continuous time and cannot stop at a
    block's samples: ``ct.input_output_response`` on a loop with a
    sampled block would hold its states still, so the block refuses;
    `systems.simulate` samples it.
    """


@dataclass(frozen=True)
class Declaration:
    """What a block declares about itself (or is assumed to, see `declared`).

    Attributes
    ----------
    feedthrough : ndarray of bool, shape (noutputs, ninputs)
        Entry (j, k): output j may depend on input k at the same instant.
    declared : bool
        False where the block declares nothing and `feedthrough` is the
        conservative reading of `declaration`.
    rules : dict
        Parameter name to its check ``rule(name, value) -> value``; a
        parameter without a rule must be finite where numeric.
    state_bounds : dict
        State name to the magnitude past which the block's state is
        meaningless (a simulation past it has diverged).
    shared : frozenset of str
        Parameter names the block shares with other blocks on purpose
        (the same quantity: equal values are required).
    construction : dict
        Construction arguments that determine the block's behaviour but
        live outside ``params`` (a noise seed, say), JSON types only.
    kernel : Kernel or None
        The block's equations for the compiled path.
    kernel_params : tuple of str
        The block's parameter names that fill the kernel's `params`.
    causes : tuple of str
        What, in this block, typically makes a simulation of a loop with
        it diverge (said in the error that reports the divergence).
    vectorized : bool
        Whether the block's python-control functions broadcast over a
        trailing axis of columns (states and inputs of shape (n, K), ``t``
        a float or K times), so that a simulation may evaluate many time
        points or variants in one call.  A kernel always does; a plain
        python-control block is taken not to.
    sampling : Sampling or None
        For a sampled block (`blocks.sampled`): when it runs.  Its states
        are then its law's, then its held outputs (``<output>_held``),
        then, with a delay, the outputs waiting for the next sample
        (``<output>_next``); between samples they stand still, and its
        outputs are the held ones (no feedthrough).
    law : blocks.discrete.Law or None
        For a sampled block: its equations at a sample.
    """

    feedthrough: np.ndarray
    declared: bool = True
    rules: Mapping = field(default_factory=dict)
    state_bounds: Mapping = field(default_factory=dict)
    shared: frozenset = frozenset()
    construction: Mapping = field(default_factory=dict)
    kernel: Kernel = None
    kernel_params: tuple = ()
    causes: tuple = ()
    vectorized: bool = False
    sampling: Sampling = None
    law: object = None

    @property
    def has_feedthrough(self):
        """Whether any output may read any input."""
        return bool(self.feedthrough.any())

    def rule(self, name):
        """The check of parameter `name` (`check_any` without one)."""
        return self.rules.get(name, check_any)

    def pack(self, params):
        """The kernel's scalar parameter arguments from a params dict (a
        sampled block's: its law's, `blocks.discrete.Law.packed`; none for a
        block without either, whose equations are its matrices)."""
        if self.law is not None:
            return self.law.packed(params)
        if self.kernel is None:             # a linear block: its matrices
            return ()
        return self.kernel.pack([params[name] for name in self.kernel_params])


def _feedthrough_matrix(value, outputs, inputs, name):
    """A declared feedthrough as a (noutputs, ninputs) boolean matrix."""
    ny, nu = len(outputs), len(inputs)
    if isinstance(value, bool | np.bool_):
        return np.full((ny, nu), bool(value))
    if isinstance(value, Mapping):
        matrix = np.zeros((ny, nu), dtype=bool)
        for output, read in value.items():
            if output not in outputs:
                raise ValueError(f"block '{name}': feedthrough names output "
                                 f"{output!r}, which it does not have")
            for signal in read:
                if signal not in inputs:
                    raise ValueError(
                        f"block '{name}': feedthrough of {output!r} names "
                        f"input {signal!r}, which it does not have")
                matrix[outputs.index(output), inputs.index(signal)] = True
        return matrix
    raise TypeError(f"block '{name}': feedthrough must be True, False or a "
                    f"dict output -> inputs read, got {value!r}")


def _check_signature(function, role, expected, name):
    """The kernel function takes `expected` arguments (names where given)."""
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):
        return                    # a builtin or compiled function
    arguments = list(signature.parameters)
    if len(arguments) != len(expected) or any(
            p.kind not in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
            for p in signature.parameters.values()):
        raise TypeError(
            f"block '{name}': kernel {role} must take {len(expected)} "
            f"positional arguments ({', '.join(expected)}), it takes "
            f"({', '.join(arguments)})")
    for given, wanted in zip(arguments, expected, strict=True):
        if wanted.isidentifier() and given != wanted:
            raise TypeError(
                f"block '{name}': kernel {role} takes ({', '.join(arguments)})"
                f"; expected ({', '.join(expected)}): arguments are t, the "
                "states, the inputs and the parameters, by name and in order")


def _wrappers(kernel, pack, nx, ny, name):
    """python-control's updfcn and outfcn calling the kernel (each result
    checked to hold one value per state or output)."""
    both, update, output = (kernel.output_and_update, kernel.update,
                            kernel.output)
    if both is not None:
        def updfcn(t, x, u, params):
            return returned(both(t, *entries(x), *entries(u),
                                 *pack(params))[1], nx, name, both,
                            'derivatives')

        def outfcn(t, x, u, params):
            return returned(both(t, *entries(x), *entries(u),
                                 *pack(params))[0], ny, name, both,
                            'outputs')

        return (updfcn if nx else None), outfcn
    updfcn = outfcn = None
    if update is not None:
        def updfcn(t, x, u, params):
            return returned(update(t, *entries(x), *entries(u),
                                   *pack(params)), nx, name, update,
                            'derivatives')
    if output is not None and kernel.feedthrough:
        def outfcn(t, x, u, params):
            return returned(output(t, *entries(x), *entries(u),
                                   *pack(params)), ny, name, output,
                            'outputs')
    elif output is not None:
        def outfcn(t, x, u, params):
            return returned(output(t, *entries(x), *pack(params)), ny,
                            name, output, 'outputs')
    return updfcn, outfcn


class Block(ct.NonlinearIOSystem):
    """A python-control block that declares what a simulation needs to know.

    Either give a `kernel` (the block's equations; its python-control
    update and output functions are then thin wrappers calling it) or, for
    a block whose equations cannot be a kernel, `updfcn` and `outfcn` as
    for `control.nlsys`, with the declarations.

    Parameters
    ----------
    kernel : Kernel, optional
        The block's equations.
    updfcn, outfcn : callable, optional
        python-control's functions ``(t, x, u, params)``, without a kernel.
    inputs, outputs, states : list of str
        Signal names, as for `control.nlsys`.
    params : dict
        Parameter values (checked by `rules` first).
    name : str
        System name.
    feedthrough : bool or dict, optional
        Which inputs an output reads at the same instant: True (all reach
        all), False (none) or ``{output: [inputs]}``.  With a kernel it
        follows the kernel (a dict may refine it); without one it must be
        given unless `outfcn` is None (outputs = states: none).
    rules : dict, optional
        Parameter name to ``rule(name, value) -> checked value``; applied
        to `params` here and to every override at simulation time.
    state_bounds : dict, optional
        State name to the magnitude past which the state is meaningless.
    shared : iterable of str, optional
        Parameter names shared with other blocks on purpose (the same
        physical quantity or gain); any other parameter name that two
        blocks of a loop both have is refused as a clash.
    construction : dict, optional
        Construction arguments outside ``params`` (JSON types), part of
        what identifies the block's behaviour (a study's record key).
    kernel_params : dict, optional
        Kernel parameter name to the block's parameter name, where they
        differ (`blocks.prefixed` renames a block's parameters so).
    causes : iterable of str, optional
        Likely causes of a divergence that lie in this block (e.g. "the
        wrong sign_b0"), for the error that reports one.
    vectorized : bool, optional
        Without a kernel: whether `updfcn` and `outfcn` broadcast over a
        trailing axis of columns (see `Declaration.vectorized`); False
        unless given.  A kernel block always does.
    period : float, optional
        A sampled block: its equations run once a sample, every `period`
        seconds (`blocks.discrete.Sampling`), its kernel's ``update`` (or
        `updfcn`) giving the next state from the sampled inputs, its
        outputs held until the next sample.  `blocks.sampled` makes one
        of a continuous block.
    phase : float, optional
        With `period`: the first sample's offset, in ``[0, period)``.
    delay : bool, optional
        With `period`: apply the outputs computed at a sample at the
        next one (a computation delay of one period).
    law : blocks.discrete.Law, optional
        With `period`: the equations at a sample, where they are not the
        kernel or functions given (`blocks.sampled` gives them).

    Raises
    ------
    blocks.KernelIdentityError
        Where the kernel reads a value its compiled identity cannot hold
        (`blocks.Kernel`), naming the block, the function and the value.
    """

    def __init__(self, kernel=None, updfcn=None, outfcn=None, *, inputs,
                 outputs, states=None, params=None, name=None,
                 feedthrough=None, rules=None, state_bounds=None, shared=(),
                 construction=None, kernel_params=None, causes=(),
                 vectorized=False, period=None, phase=0.0, delay=False,
                 law=None):
        if period is not None or law is not None:
            self._init_sampled(
                kernel, updfcn, outfcn, law, sampling(period, phase, delay,
                                                      name),
                inputs=inputs, outputs=outputs, states=states,
                params=params, name=name, rules=rules,
                state_bounds=state_bounds, shared=shared,
                construction=construction, kernel_params=kernel_params,
                causes=causes)
            return
        params = dict(params or {})
        rules = dict(rules or {})
        for key in params:
            params[key] = rules.get(key, check_any)(key, params[key])
        inputs, outputs = list(inputs), list(outputs)
        states = list(states or [])
        if kernel is not None:
            if updfcn is not None or outfcn is not None:
                raise TypeError(f"block '{name}': give a kernel or "
                                "updfcn/outfcn, not both")
            names = self._kernel_names(kernel, kernel_params, params,
                                       states, inputs, outputs, name)
            updfcn, outfcn = _wrappers(kernel, lambda p: kernel.pack(
                [p[n] for n in names]), len(states), len(outputs), name)
            declared = kernel.feedthrough if feedthrough is None \
                else feedthrough
        else:
            names = ()
            if feedthrough is None and outfcn is not None:
                raise TypeError(
                    f"block '{name}': declare its feedthrough (True, False "
                    "or which inputs each output reads)")
            declared = bool(outfcn is not None) if feedthrough is None \
                else feedthrough
        super().__init__(updfcn, outfcn, inputs=inputs, outputs=outputs,
                         states=states or None, params=params, name=name)
        matrix = _feedthrough_matrix(declared, outputs, inputs, self.name)
        if kernel is not None and matrix.any() and not kernel.feedthrough:
            raise ValueError(f"block '{self.name}': its kernel's output does "
                             "not take inputs, so it has no feedthrough")
        if outfcn is None and matrix.any():
            raise ValueError(f"block '{self.name}': outputs = states cannot "
                             "have feedthrough")
        bounds = dict(state_bounds or {})
        unknown = sorted(set(bounds) - set(states))
        if unknown:
            raise ValueError(f"block '{self.name}': bounds of states it does "
                             f"not have: {unknown}")
        for label, bound in bounds.items():
            if not bound > 0:
                raise ValueError(f"block '{self.name}': bound of {label!r} "
                                 f"must be positive, got {bound!r}")
        shared = frozenset(shared)
        unknown = sorted(shared - set(params))
        if unknown:
            raise ValueError(f"block '{self.name}': shares parameters it "
                             f"does not have: {unknown}")
        self.declaration = Declaration(
            feedthrough=matrix, declared=True, rules=rules,
            state_bounds=bounds, shared=shared,
            construction=dict(construction or {}), kernel=kernel,
            kernel_params=names, causes=tuple(causes),
            vectorized=kernel is not None or bool(vectorized))

    def _init_sampled(self, kernel, updfcn, outfcn, law, timing, *, inputs,
                      outputs, states, params, name, rules, state_bounds,
                      shared, construction, kernel_params, causes):
        """A sampled block (see `Declaration.sampling`)."""
        params = dict(params or {})
        rules = dict(rules or {})
        for key in params:
            params[key] = rules.get(key, check_any)(key, params[key])
        inputs, outputs = list(inputs), list(outputs)
        states = list(states or [])
        names = ()
        if law is None and kernel is not None:
            names = self._kernel_names(kernel, kernel_params, params,
                                       states, inputs, outputs, name)
            law = DiscreteKernelLaw(kernel, names, len(states), len(outputs),
                                    name)
        elif law is None:
            if updfcn is None and states:
                raise TypeError(f"block '{name}': a sampled block with "
                                "states needs the next state (a kernel's "
                                "update, or updfcn)")
            law = PlainLaw(updfcn, outfcn, len(states), len(outputs), name)
        elif hasattr(law, 'names'):
            names = law.names
        held = [f'{y}_held' for y in outputs]
        waiting = [f'{y}_next' for y in outputs] if timing.delay else []
        start, stop = len(states), len(states) + len(outputs)

        def refuse(t, x, u, params):
            raise SampledBlockError(
                f"block '{self.name}' is sampled every {timing.period:g} s: "
                "python-control integrates continuous time and cannot stop "
                "at its samples (ct.input_output_response would hold its "
                "states still); simulate the loop with systems.simulate, "
                "which samples it")

        def hold(t, x, u, params):
            return x[start:stop]

        ct.NonlinearIOSystem.__init__(
            self, refuse, hold, inputs=inputs, outputs=outputs,
            states=[*states, *held, *waiting], params=params, name=name)
        bounds = dict(state_bounds or {})
        unknown = sorted(set(bounds) - set(states))
        if unknown:
            raise ValueError(f"block '{self.name}': bounds of states it does "
                             f"not have: {unknown}")
        shared = frozenset(shared)
        unknown = sorted(shared - set(params))
        if unknown:
            raise ValueError(f"block '{self.name}': shares parameters it "
                             f"does not have: {unknown}")
        self.declaration = Declaration(
            feedthrough=np.zeros((len(outputs), len(inputs)), dtype=bool),
            declared=True, rules=rules, state_bounds=bounds, shared=shared,
            construction=dict(construction or {}), kernel=None,
            kernel_params=names, causes=tuple(causes), vectorized=True,
            sampling=timing, law=law)

    @classmethod
    def _kernel_names(cls, kernel, kernel_params, params, states, inputs,
                      outputs, name):
        """The block's names of its kernel's parameters, in the kernel's
        order (`kernel_params` maps a kernel's name to the block's), the
        kernel checked against the block's signals and its identity."""
        mapping = dict(kernel_params or {})
        names = tuple(mapping.get(k, k) for k in kernel.params)
        missing = [n for n in names if n not in params]
        if missing:
            raise ValueError(f"block '{name}': the kernel takes "
                             f"parameters {missing} that params lacks")
        cls._check_kernel(kernel, states, inputs, outputs, name)
        check_identity(kernel, name)
        return names

    @staticmethod
    def _check_kernel(kernel, states, inputs, outputs, name):
        params = list(kernel.argument_params)
        signals = ['t', *states, *inputs, *params]
        if kernel.output_and_update is not None:
            _check_signature(kernel.output_and_update, 'output_and_update',
                             signals, name)
            return
        if kernel.update is not None:
            _check_signature(kernel.update, 'update', signals, name)
        elif states:
            raise TypeError(f"block '{name}': its kernel has no update for "
                            f"its states {states}")
        if kernel.output is None:
            if list(outputs) != list(states):
                raise TypeError(f"block '{name}': a kernel without output "
                                "needs outputs equal to the states")
        else:
            _check_signature(kernel.output, 'output',
                             ['t', *states, *inputs, *params]
                             if kernel.feedthrough
                             else ['t', *states, *params], name)


def declaration(sys):
    """The `Declaration` of any python-control system.

    A `Block` gives its own.  Any other system gets the conservative
    reading (``declared`` False): no rules, bounds or shared names, no
    kernel, and feedthrough from what python-control itself says: none for
    a block without an output function, its ``D`` matrix for a linear
    block, every input to every output otherwise (an interconnect
    included).
    """
    own = getattr(sys, 'declaration', None)
    if isinstance(own, Declaration):
        return own
    ny, nu = sys.noutputs, sys.ninputs
    if isinstance(sys, ct.StateSpace) and not isinstance(
            sys, ct.InterconnectedSystem):
        matrix = np.asarray(sys.D, dtype=float) != 0
    elif isinstance(sys, ct.NonlinearIOSystem) and getattr(
            sys, 'outfcn', None) is None:
        matrix = np.zeros((ny, nu), dtype=bool)
    else:
        matrix = np.ones((ny, nu), dtype=bool)
    return Declaration(feedthrough=matrix.reshape(ny, nu), declared=False)

