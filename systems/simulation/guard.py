"""What stops a run that goes wrong: state bounds and the stall rule.

`DivergenceGuard` checks the solver's state after every step: a state
past its bound, a non-finite state, or a run that would need more steps
than its budget ends the run with `DivergenceError`, instead of letting a
stiff solver grind for minutes; its errors name the likely causes the
loop's blocks declare (`systems.simulation.diagnosis`).

The stall rule
--------------
A run may take at most ``step_budget`` solver steps; by default
`STEPS_PER_SECOND` (100,000) per simulated second of its span, plus
`STEPS_PER_STOP` (20) for each instant where the run stops and restarts
its solver (a sample of a sampled block, a jump of a set-point given as
steps: `systems.simulation.schedule`), and at least `STALL_EVIDENCE`
(10,000).  From its `STALL_EVIDENCE`-th step on, it
is stopped as soon as its average pace since the start (steps per
simulated second) would, over the whole span, overrun the budget: with
``n`` steps taken by time ``t``, when ``n * (tf - t0) > step_budget * (t -
t0)``; and in any case when ``n`` exceeds the budget.  With the default
budget the rule reads: stop once the average pace exceeds 100,000 steps
per simulated second (plus 20 per stop: 300,000 for a block sampled at
10 kHz).  The average over the whole run so far, not over
the last few hundred steps (the earlier rule, which stopped a 300 s run
at t = 1.5 s), is what tells long from stuck: a transient that costs many
steps (a set-point step, a start from far) is amortized by the quiet time
that follows it, while a run whose steps have collapsed keeps a pace
beyond any legitimate one.

The default budget sits between the paces of legitimate and stuck runs
with room on both sides: legitimate runs (long ones, a noisy or a
quantized sensor) keep their average pace well below `STEPS_PER_SECOND`,
and stuck ones (absurd gains, a current loop's ``Ti`` near zero) exceed
it by their 10,000th step, about a second of computing, so every
legitimate run completes and every stuck one stops early.
``python benchmarks/step_counts.py`` prints the steps and the largest
average pace of each such case (``--long`` adds 300 s runs), as seen step
by step on the numpy path; the compiled routes apply the same rule
(`stall_code`) after each of their own steps.

A restart begins again at order 1 from a small step, so a sampled loop
pays a few steps at every sample whatever its pace between samples: the
allowance per stop keeps a fast-sampled loop from being taken for a
stuck one (without it a loop sampled at 10 kHz, about 6 steps per
sample, was stopped at t = 0.08 s of a healthy 16 s run).  The most
measured is 5.9 steps per stop beyond the continuous pace (a PID loop
sampled at 10 kHz, on CVODE); ``STEPS_PER_STOP`` is three times that.
"""

import copy
import math

import control as ct
import numpy as np

import blocks
from systems.errors import DivergenceError
from systems.simulation.diagnosis import CAUSE_KINDS, likely_causes
from systems.simulation.schedule import restart_instants

__all__ = ['DivergenceGuard', 'VariantsFailedError', 'stall_code',
           'default_step_budget', 'STEPS_PER_SECOND',
           'STEPS_PER_STOP', 'STALL_EVIDENCE', 'GENERIC_STATE_BOUND']

#: Bound of the states whose block declares none (filters, estimates, a
#: user's blocks): far beyond any meaningful value.
GENERIC_STATE_BOUND = 1e9

#: Pace of the default step budget [steps per simulated second]: twice
#: the most a legitimate run was measured to take (a quantized encoder),
#: half the least of the stuck runs (see the module notes).
STEPS_PER_SECOND = 100_000

#: Allowance of the default step budget for each stop of a run (a sample,
#: a set-point jump) [steps]: three times the most measured (see the
#: module notes).
STEPS_PER_STOP = 20

#: Steps after which the average pace is trusted (and the least default
#: budget): about a second of computing.
STALL_EVIDENCE = 10_000


def default_step_budget(t0, tf, stops=0):
    """The step budget of a run over ``[t0, tf]`` that stops and restarts
    its solver `stops` times (see the stall rule)."""
    return max(STALL_EVIDENCE, math.ceil(STEPS_PER_SECOND * (tf - t0)
                                         + STEPS_PER_STOP * stops))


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

    The numpy path calls it after every step (``step_check``); for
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
    steps : Steps or None, optional
        The set-point, where given as steps: its jumps are stops of the
        run, with the samples, for the default budget
        (`systems.simulation.schedule.restart_instants`).
    """

    def __init__(self, loop, t0, tf, state_bounds, step_budget=None,
                 steps=None):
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
        self._loop = loop
        self._causes = None
        self.t0, self.span = t0, tf - t0
        self.budget = step_budget if step_budget is not None else \
            default_step_budget(t0, tf,
                                restart_instants(loop, t0, tf, steps).size)
        self.steps, self.started = 0, False
        self.last = None            # (t, x) of the last call

    @property
    def causes(self):
        """Kind of failure -> its likely causes (`likely_causes`), read
        from the loop's blocks when an error first needs them."""
        if self._causes is None:
            self._causes = {kind: likely_causes(self._loop, kind)
                            for kind in CAUSE_KINDS}
        return self._causes

    def fresh(self):
        """This guard as it was before its first call: the same bounds,
        budget and loop, no steps counted."""
        guard = copy.copy(self)
        guard.steps, guard.started, guard.last = 0, False, None
        return guard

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
                raise VariantsFailedError(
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
                raise VariantsFailedError(range(x.shape[0]), "stalled")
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


class VariantsFailedError(Exception):
    """Raised in a batch: the variants at `columns` (positions in it) failed.

    A batch step check raises it to name the variants at fault; those
    then run alone, where their own error is raised.
    """

    def __init__(self, columns, message=None):
        super().__init__(message or f"variants {list(columns)} failed")
        self.columns = list(columns)
