"""A sampled block's timing and its equations at a sample.

A digital controller reads its inputs at the sample instants ``t_k =
phase + k * period`` (computed from the integer k, never accumulated),
computes its outputs and its next state from them, and holds the outputs
until the next sample (a zero-order hold); with a computation delay of
one period the outputs computed at ``t_k`` are applied at ``t_{k+1}``.
`Sampling` is that timing; a law is the block's equations at a sample,
``(next state, outputs) = law(t_k, state, sampled inputs)``, one class
per kind:

* `DiscreteKernelLaw`: a `blocks.Kernel` whose ``update`` gives the next
  state (a discrete kernel, ``blocks.Block(kernel, ..., period=...)``);
* `EulerLaw`: a continuous kernel stepped once a sample by forward Euler,
  ``x + period * update(...)`` (the usual embedded implementation);
* `LinearLaw`: a discrete state space ``A x + B u``, ``C x + D u`` (a
  python-control ``ct.c2d`` result, or a linear block discretized);
* `PlainLaw`: python-control's discrete ``updfcn`` and ``outfcn`` (a
  ``ct.nlsys(..., dt=period)``), or a continuous ``updfcn`` stepped by
  Euler: Python only (the compiled path needs a kernel).

At a sample instant every block due first gives its outputs (`outputs`:
a law with `feedthrough` after the blocks it reads), then its next state
(`next_state`) from the inputs as they then are.  Each law runs in Python
(the numpy path) and gives the compiled path what it compiles (`packed`
parameters; the generated code calls the same kernel functions).  The
equations stay the block's own: the Euler law calls the continuous
kernel, it does not copy it.
"""

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .kernel import Kernel, entries, returned

__all__ = ['Sampling', 'sampling', 'Law', 'DiscreteKernelLaw', 'EulerLaw',
           'LinearLaw', 'PlainLaw']


class Sampling(NamedTuple):
    """When a sampled block runs: every `period` seconds from `phase`.

    Attributes
    ----------
    period : float
        The sample period [s], positive and finite.
    phase : float
        The first sample's offset [s], ``0 <= phase < period``: samples at
        ``phase + k * period`` for every integer k.
    delay : bool
        A computation delay of one period: the outputs computed at a
        sample are applied at the next one.
    """

    period: float
    phase: float = 0.0
    delay: bool = False

    def instants(self, t0, tf):
        """The sample instants in ``[t0, tf]``, each ``phase + k*period``."""
        first = math.ceil((t0 - self.phase) / self.period - 1e-9)
        last = math.floor((tf - self.phase) / self.period + 1e-9)
        times = self.phase + np.arange(first, last + 1) * self.period
        return times[(times >= t0 - 1e-9 * self.period)
                     & (times <= tf + 1e-9 * self.period)]


def sampling(period, phase=0.0, delay=False, name=None):
    """A checked `Sampling` (the errors name `name`, the block).

    Raises
    ------
    TypeError
        For a period that is no real number (``True``: python-control's
        discrete time without a period), or a `delay` that is no bool.
    ValueError
        For a period that is not positive and finite, or a phase outside
        ``[0, period)``.
    """
    where = f"block '{name}': " if name else ''
    if isinstance(period, bool) or not isinstance(
            period, int | float | np.integer | np.floating):
        raise TypeError(
            f"{where}the sample period must be a positive number of "
            f"seconds, got {period!r}" + (
                " (dt=True: python-control's discrete time without a "
                "period; give the period, e.g. dt=0.001)"
                if period is True else ''))
    period = float(period)
    if not 0 < period < math.inf:
        raise ValueError(f"{where}the sample period must be positive and "
                         f"finite, got {period!r}")
    if isinstance(phase, bool) or not isinstance(
            phase, int | float | np.integer | np.floating):
        raise TypeError(f"{where}the sample phase must be a number of "
                        f"seconds, got {phase!r}")
    phase = float(phase)
    if not 0 <= phase < period:
        raise ValueError(f"{where}the sample phase must be in [0, period) "
                         f"= [0, {period:g}) s, got {phase!r}")
    if not isinstance(delay, bool | np.bool_):
        raise TypeError(f"{where}delay must be True or False, got "
                        f"{delay!r}")
    return Sampling(period, phase, bool(delay))


class Law:
    """A sampled block's equations at a sample (subclasses, one a kind).

    Attributes
    ----------
    compilable : bool
        Whether the compiled path can run it (it needs a kernel or
        matrices).
    feedthrough : bool
        Whether its outputs read its inputs at the sample.
    """

    compilable = True

    @property
    def npacked(self):
        """How many values `packed` gives (a compilable law)."""
        raise NotImplementedError

    def packed(self, params):
        """The law's parameter values for one run: a tuple of floats for
        a compilable law (the compiled path's buffer holds them)."""
        raise NotImplementedError

    def outputs(self, t, state, inputs, packed):
        """The outputs at a sample, a list of floats (`state` and
        `inputs` 1-D float arrays, `packed` what `packed` gave)."""
        raise NotImplementedError

    def next_state(self, t, state, inputs, packed):
        """The state at the next sample, a list of floats."""
        raise NotImplementedError


def _kernel_pack(kernel, names, params):
    return kernel.pack([params[name] for name in names])


def _kernel_outputs(kernel, t, x, u, P, noutputs, name):
    """A kernel's outputs at (t, x, u), from whichever form it has."""
    if kernel.output_and_update is not None:
        both = kernel.output_and_update
        return returned(both(t, *x, *u, *P)[0], noutputs, name, both,
                        'outputs')
    if kernel.output is None:
        return list(x[:noutputs])
    args = (t, *x, *u, *P) if kernel.feedthrough else (t, *x, *P)
    return returned(kernel.output(*args), noutputs, name, kernel.output,
                    'outputs')


def _kernel_update(kernel, t, x, u, P, nstates, name):
    function = kernel.output_and_update or kernel.update
    if function is None:
        return ()
    values = function(t, *x, *u, *P)
    if kernel.output_and_update is not None:
        values = values[1]
    return returned(values, nstates, name, function, 'states')


@dataclass(frozen=True)
class DiscreteKernelLaw(Law):
    """A discrete kernel: its ``update`` gives the next state.

    Attributes
    ----------
    kernel : Kernel
    names : tuple of str
        The block's parameter names that fill the kernel's ``params``.
    nstates, noutputs : int
    name : str
        The block's name (for errors).
    """

    kernel: Kernel
    names: tuple
    nstates: int
    noutputs: int
    name: str

    @property
    def feedthrough(self):
        return self.kernel.feedthrough

    @property
    def npacked(self):
        return len(self.kernel.argument_params)

    def packed(self, params):
        return _kernel_pack(self.kernel, self.names, params)

    def outputs(self, t, state, inputs, packed):
        return list(_kernel_outputs(self.kernel, t, entries(state),
                                    entries(inputs), packed, self.noutputs,
                                    self.name))

    def next_state(self, t, state, inputs, packed):
        return list(_kernel_update(self.kernel, t, entries(state),
                                   entries(inputs), packed, self.nstates,
                                   self.name))


@dataclass(frozen=True)
class EulerLaw(Law):
    """A continuous kernel stepped by forward Euler once a sample.

    ``next = x + period * update(t, x, u)``; the outputs are the
    kernel's at the sample.  The packed parameters end with `period`.

    Attributes
    ----------
    kernel, names, nstates, noutputs, name
        As `DiscreteKernelLaw`, the kernel a continuous one.
    period : float
    """

    kernel: Kernel
    names: tuple
    nstates: int
    noutputs: int
    name: str
    period: float

    @property
    def feedthrough(self):
        return self.kernel.feedthrough

    @property
    def npacked(self):
        return len(self.kernel.argument_params) + 1

    def packed(self, params):
        return (*_kernel_pack(self.kernel, self.names, params), self.period)

    def outputs(self, t, state, inputs, packed):
        return list(_kernel_outputs(self.kernel, t, entries(state),
                                    entries(inputs), packed[:-1],
                                    self.noutputs, self.name))

    def next_state(self, t, state, inputs, packed):
        x = entries(state)
        rate = _kernel_update(self.kernel, t, x, entries(inputs),
                              packed[:-1], self.nstates, self.name)
        return [a + packed[-1] * d for a, d in zip(x, rate, strict=True)]


@dataclass(frozen=True, eq=False)
class LinearLaw(Law):
    """A discrete state space: ``x' = A x + B u``, ``y = C x + D u``.

    The packed parameters are the entries of A, B, C and D, row by row.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @property
    def nstates(self):
        return self.A.shape[0]

    @property
    def feedthrough(self):
        return bool(np.any(self.D != 0))

    @property
    def npacked(self):
        return sum(m.size for m in (self.A, self.B, self.C, self.D))

    def packed(self, params):
        return tuple(np.concatenate([np.ravel(m) for m in (
            self.A, self.B, self.C, self.D)]).tolist())

    def outputs(self, t, state, inputs, packed):
        return (self.C @ np.asarray(state, dtype=float)
                + self.D @ np.asarray(inputs, dtype=float)).tolist()

    def next_state(self, t, state, inputs, packed):
        return (self.A @ np.asarray(state, dtype=float)
                + self.B @ np.asarray(inputs, dtype=float)).tolist()


@dataclass(frozen=True)
class PlainLaw(Law):
    """python-control's functions ``(t, x, u, params)`` at a sample.

    With `period` None, a discrete ``updfcn`` (the next state, as
    ``ct.nlsys(..., dt=...)`` takes it); with a period, a continuous one
    stepped by forward Euler.  ``outfcn`` None: the outputs are the
    states.  Python only: the compiled path needs a kernel.
    """

    updfcn: object
    outfcn: object
    nstates: int
    noutputs: int
    name: str
    period: float = None

    compilable = False

    @property
    def feedthrough(self):
        return self.outfcn is not None

    def packed(self, params):
        return params

    def outputs(self, t, state, inputs, packed):
        x = np.asarray(state, dtype=float)
        y = x[:self.noutputs] if self.outfcn is None else np.asarray(
            self.outfcn(t, x, np.asarray(inputs, dtype=float), packed),
            dtype=float).reshape(-1)
        if y.size != self.noutputs:
            raise ValueError(f"block '{self.name}' returned {y.size} "
                             f"outputs, expected {self.noutputs}")
        return y.tolist()

    def next_state(self, t, state, inputs, packed):
        if not self.nstates:
            return []
        x = np.asarray(state, dtype=float)
        value = np.asarray(self.updfcn(t, x, np.asarray(inputs, dtype=float),
                                       packed), dtype=float).reshape(-1)
        if value.size != self.nstates:
            raise ValueError(f"block '{self.name}' returned {value.size} "
                             f"states, expected {self.nstates}")
        if self.period is not None:
            value = x + self.period * value
        return value.tolist()
