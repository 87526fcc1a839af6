"""What stops a run that goes wrong, and what the error then says.

`DivergenceGuard` checks the solver's state after every step: a state
past its bound, a non-finite state, or a run that would need more steps
than its budget ends the run with `DivergenceError`, instead of letting a
stiff solver grind for minutes.  `likely_causes` reads what the loop's
blocks declare (`blocks.declaration(b).causes`), so that an error on the
PID loop names the PID's gains, not the adaptive law's.  The other
functions turn a failure into the toolbox's typed errors, by the type of
what failed and the loop's structure, never by reading a message.

The stall rule
--------------
A run may take at most ``step_budget`` solver steps; by default
`STEPS_PER_SECOND` (100,000) per simulated second of its span, and at
least `STALL_EVIDENCE` (10,000).  From its `STALL_EVIDENCE`-th step on, it
is stopped as soon as its average pace since the start (steps per
simulated second) would, over the whole span, overrun the budget: with
``n`` steps taken by time ``t``, when ``n * (tf - t0) > step_budget * (t -
t0)``; and in any case when ``n`` exceeds the budget.  With the default
budget the rule reads: stop once the average pace exceeds 100,000 steps
per simulated second.  The average over the whole run so far, not over
the last few hundred steps (the earlier rule, which stopped a 300 s run
at t = 1.5 s), is what tells long from stuck: a transient that costs many
steps (a set-point step, a start from far) is amortized by the quiet time
that follows it, while a run whose steps have collapsed keeps a pace
beyond any legitimate one.

Measured with LSODA at rtol 1e-8, atol 1e-10 (``python
benchmarks/step_counts.py --long`` prints these); the pace is the largest
average from the 10,000th step on:

=============================================  =========  ==============
run                                            steps      pace [1/s]
=============================================  =========  ==============
paper scenario, adaptive / PID (16 s)          3405/2319  (under 10,000)
rich reference 300 s, ideal current            297,603    999
rich reference 300 s, current loop             911,185    3,200
noisy sensor, paper scenario                   26,733     1,670
12-bit encoder, paper scenario, adaptive       249,835    44,100
12-bit encoder, paper scenario, PID            429,514    47,200
absurd gains (hypothesis), 0.3 s               stuck      192,000 (a)
Ti = 1e-7 s, adaptive / PID, 5 s               stuck      1.65e6/244,000
=============================================  =========  ==============

(a) This row and the next: at the 10,000th step; the absurd gains' pace
grows as their steps collapse (812,000 by the 60,000th).  Every
legitimate run completes; every stuck one stops at its 10,000th step,
about a second of computing.  A wrong sign of b0 (483 steps) and
estimates far off (121 steps) leave the states' bounds first.
"""

import math

import control as ct
import numpy as np

import blocks

from . import fast
from .errors import AlgebraicLoopError, DivergenceError, SimulationError

__all__ = ['DivergenceGuard', 'stall_code', 'likely_causes',
           'default_step_budget',
           'with_causes', 'solver_failure', 'control_failure',
           'STEPS_PER_SECOND', 'STALL_EVIDENCE', 'GENERIC_STATE_BOUND']

#: Bound of the states whose block declares none (filters, estimates, a
#: user's blocks): far beyond any meaningful value.
GENERIC_STATE_BOUND = 1e9

#: Pace of the default step budget [steps per simulated second]: twice
#: the most a legitimate run was measured to take (a quantized encoder),
#: half the least of the stuck runs (see the module notes).
STEPS_PER_SECOND = 100_000

#: Steps after which the average pace is trusted (and the least default
#: budget): about a second of computing.
STALL_EVIDENCE = 10_000

#: Causes any loop may have, by what went wrong.
_GENERIC_CAUSES = {
    'divergence': ("parameter overrides or an initial state far from "
                   "where the loop can recover",),
    'stall': ("a block that forces tiny solver steps (a quantizing "
              "sensor, a discontinuous or very fast block): raise "
              "step_budget for a run that is slow on purpose",),
    'solver': ("a discontinuous block, or tolerances (solve_ivp_kwargs) "
               "too tight for the method",),
}


def default_step_budget(t0, tf):
    """The step budget of a run over ``[t0, tf]`` (see the stall rule)."""
    return max(STALL_EVIDENCE, math.ceil(STEPS_PER_SECOND * (tf - t0)))


def _leaves(loop):
    if isinstance(loop, ct.InterconnectedSystem):
        return blocks.leaf_blocks(loop.syslist)
    return [loop]


def likely_causes(loop, kind='divergence'):
    """The likely causes of a failure of `loop`, for an error's message.

    Parameters
    ----------
    loop : NonlinearIOSystem
    kind : {'divergence', 'stall', 'solver'}
        What went wrong: a state left its bound, the steps collapsed, or
        the solver failed.

    Returns
    -------
    tuple of str
        What its blocks declare (`blocks.Declaration.causes`), the blocks
        that declare nothing (plain python-control blocks: their
        equations), then the causes any loop may have.
    """
    causes = []
    for block in _leaves(loop):
        declared = blocks.declaration(block)
        causes += declared.causes
        if not declared.declared:
            causes.append(f"the equations of block '{block.name}' (a plain "
                          "python-control block: it declares no causes)")
    return tuple(dict.fromkeys([*causes, *_GENERIC_CAUSES[kind]]))


def _parts(loop):
    """Each leaf block with the offset of its states in the loop's."""
    if not isinstance(loop, ct.InterconnectedSystem):
        return [(loop, 0)]
    parts = []
    for block, offset in zip(loop.syslist, loop.state_offset, strict=True):
        if isinstance(block, ct.InterconnectedSystem):
            parts += [(inner, offset + start) for inner, start in
                      _parts(block)]
        else:
            parts.append((block, offset))
    return parts


class DivergenceGuard:
    """A per-step check of the solver's state: bounds and the stall rule.

    The fast path calls it after every step (``step_check``); for
    python-control it runs as a solve_ivp event (`fast.with_step_check`).
    See the module notes for the stall rule.

    Parameters
    ----------
    loop : NonlinearIOSystem
    t0, tf : float
        The run's span [s].
    state_bounds : dict
        Checked bounds by state label (`validation.check_state_bounds`),
        overriding the blocks' declared ones.
    step_budget : int or None
        Most steps of the run; None for `default_step_budget`.
    """

    def __init__(self, loop, t0, tf, state_bounds, step_budget=None):
        bounds = np.full(loop.nstates, GENERIC_STATE_BOUND)
        for block, offset in _parts(loop):
            for state, bound in blocks.declaration(
                    block).state_bounds.items():
                bounds[offset + block.state_labels.index(state)] = bound
        for label, bound in state_bounds.items():
            bounds[loop.state_labels.index(label)] = bound
        self.bounds, self.labels = bounds, list(loop.state_labels)
        self.given = set(state_bounds)
        self.name = loop.name
        self.causes = {kind: likely_causes(loop, kind)
                       for kind in _GENERIC_CAUSES}
        self.t0, self.span = t0, tf - t0
        self.budget = (default_step_budget(t0, tf) if step_budget is None
                       else step_budget)
        self.steps, self.started = 0, False
        self.last = None            # (t, x) of the last call

    def __call__(self, t, x):
        """Check the state x (n,), or the states x (B, n) of a batch.

        In a batch of several variants, the ones at fault are named by
        `fast.VariantsFailedError` (they then run alone, where this raises
        their own `DivergenceError`).
        """
        self.last = (t, x)
        outside = ~(np.abs(x) <= self.bounds)      # NaN is outside too
        batch = x.ndim == 2 and x.shape[0] > 1
        if outside.any():
            if batch:
                raise fast.VariantsFailedError(
                    np.flatnonzero(outside.any(axis=1)), "a state diverged")
            x, outside = x.reshape(-1), outside.reshape(-1)
            k = int(np.flatnonzero(outside)[0])
            raise self.divergence(t, k, x[k])
        if not self.started:               # the call at the start
            self.started = True
            return
        self.steps += 1
        if stall_code(self.steps, t - self.t0, self.span, self.budget):
            if batch:
                # Which variant stalls the shared steps is unknown: all
                # run alone (the cost of running the batch apart).
                raise fast.VariantsFailedError(range(x.shape[0]), "stalled")
            raise self.stall(t, self.steps)

    def divergence(self, t, k, value, steps=None, detail=''):
        """The `DivergenceError` of state `k` at `value`, at time `t`.

        `detail` is said after the state (what else the run saw).
        """
        given = (', given in state_bounds' if self.labels[k] in self.given
                 else '')
        return DivergenceError(
            f"simulation of '{self.name}' diverged at t = {t:.4g} s: "
            f"state '{self.labels[k]}' reached {value:.3g} (bound "
            f"{self.bounds[k]:.3g}{given}){detail}",
            causes=self.causes['divergence'], time=t,
            steps=self.steps if steps is None else steps)

    def stall(self, t, steps, detail=''):
        """The `DivergenceError` of a run stopped by the stall rule."""
        budget, elapsed = self.budget, t - self.t0
        if steps > budget:
            why = f"{steps} solver steps, past the step budget of {budget}"
        else:
            pace = steps / elapsed if elapsed > 0 else math.inf
            why = (f"{steps} solver steps for {elapsed:.3g} s of its "
                   f"{self.span:.3g} s span; at that average pace "
                   f"({pace:.3g} steps per simulated second) it would need "
                   f"about {pace * self.span:.3g} steps, more than its step "
                   f"budget of {budget}")
        return DivergenceError(
            f"simulation of '{self.name}' stalled at t = {t:.4g} s: "
            f"{why}{detail} (raise step_budget for a run that is slow on "
            f"purpose)", causes=self.causes['stall'], time=t, steps=steps)


@blocks.jitable
def stall_code(steps, elapsed, span, budget):
    """The stall rule after a step (see the module notes).

    0: the run goes on; 1: it took more steps than its budget; 2: its
    average pace since the start (`steps` in `elapsed` seconds) would,
    over its `span`, overrun the budget.  Plain arithmetic, so that the
    compiled path's driver runs the same rule after each of its steps.
    """
    if steps > budget:
        return 1
    if steps < STALL_EVIDENCE or steps * span <= budget * elapsed:
        return 0
    return 2


def with_causes(error, loop, kind):
    """`error` (a `SimulationError`) with the likely causes of `loop`."""
    if not error.causes:
        error.causes = likely_causes(loop, kind)
    return error


def solver_failure(loop, message):
    """The `SimulationError` for a solver that gave up, with its message."""
    return SimulationError(f"simulation of '{loop.name}' failed: {message}",
                           causes=likely_causes(loop, 'solver'))


def _settles(loop, t, x, u, params):
    """Whether python-control's fixed-point sweeps settle at (t, x, u)."""
    try:
        with np.errstate(all='ignore'):
            loop.output(t, x, u, params=params)
    except RuntimeError:
        return False
    return True


def control_failure(loop, error, t, x, u, params):
    """The typed error for python-control's plain `RuntimeError`.

    python-control raises one for a solver that gave up and for
    fixed-point sweeps over the blocks' outputs that do not settle (an
    algebraic loop, or a signal that is not finite: NaN never equals
    itself) alike.  Decided from the loop's structure: with a
    direct-feedthrough cycle in its blocks' declarations
    (`fast.feedthrough_cycles`), and sweeps that do not settle at the last
    state the guard saw (`t`, `x`, input `u`), it is an
    `AlgebraicLoopError` naming the cycle's blocks; otherwise a solver
    failure, with python-control's message.
    """
    cycles = fast.feedthrough_cycles(loop)
    if cycles and not _settles(loop, t, x, u, params):
        names = [name for cycle in cycles for name in cycle]
        return AlgebraicLoopError(
            f"signals of '{loop.name}' have no consistent values at t = "
            f"{t:.4g} s: python-control's fixed-point sweeps over the "
            f"cycle of direct-feedthrough blocks "
            f"{', '.join(map(repr, names))} do not settle ({error}); break "
            "the cycle with a block that has states, or declare the "
            "feedthrough a block lacks (blocks.Block(..., feedthrough=...))",
            names, causes=likely_causes(loop, 'solver'))
    why = ('its sweeps settle at the last step' if cycles else
           'its blocks form no direct-feedthrough cycle')
    return SimulationError(
        f"simulation of '{loop.name}' failed: {error} (python-control's "
        f"words; {why}, so it is no algebraic loop: the solver gave up, or "
        "a signal became non-finite (NaN), which python-control reports "
        "as an algebraic loop)", causes=likely_causes(loop, 'solver'))
