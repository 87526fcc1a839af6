"""The worst plant in a box of factors: searched, not only sampled.

Sampling a grid cannot guarantee the worst case (MATLAB's Robust Control
Toolbox says as much of ``robstab``); a falsifier (S-TaLiRo, Breach,
PSY-TaLiRo) searches the parameter box for the least robustness with a
global optimizer.  `worst_case` does so with scipy's differential
evolution, started from a grid, every evaluation going through
`systems.sweep` (one sweep a generation: executor, store, resumable).
The margin of the plant it returns is re-simulated, not the optimizer's
number.  The margins are evaluated on the output grid refined to
`resolution` (see `systems.requirements.verification.refine`).
"""

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from systems.errors import SimulationError
from systems.loops.initial import takes_estimates
from systems.loops.variations import FACTORS, Variant, physical_variant
from systems.requirements.kinds import Margins, Requirement
from systems.requirements.verification import RESOLUTION, check_signals, refine
from systems.simulation.options import SimulationOptions
from systems.simulation.simulator import simulate
from systems.sweeps.sweep import sweep

__all__ = ['worst_case', 'WorstCase', 'box_variant', 'METHODS']

#: Search methods: scipy's differential evolution, and uniform random
#: sampling of the box at the same budget (the baseline).
METHODS = ('differential_evolution', 'random')

#: Decimals the searched values are rounded to before a run.
DECIMALS = 12

#: What the optimizer is told for a run that diverged (the history keeps
#: ``-inf``).
_DIVERGED = -1e30


@dataclass(frozen=True)
class WorstCase:
    """The plant with the least margin that a search found.

    Attributes
    ----------
    variant : Variant
        Parameter overrides of the worst plant; its ``factors`` name the
        searched factors and parameters with their values.
    margin : float
        The requirement's margin on `variant`, re-simulated (``-inf``
        where the run diverged).
    error : str or None
        The re-simulated run's error where it diverged.
    evaluations : int
        Runs the search spent.
    history : tuple of float
        Their margins, in the order evaluated (``-inf``: diverged).
    points : ndarray
        The searched values of each evaluation, one row each (columns in
        the order of ``names``), rounded to `DECIMALS` decimals.
    names : tuple of str
        The searched factors and parameters.
    grid_margin : float or None
        The least margin over the grid's points in the box, where a grid
        started the search.
    """

    variant: Variant
    margin: float
    error: object
    evaluations: int
    history: tuple
    points: np.ndarray
    names: tuple
    grid_margin: object

    @property
    def failed(self):
        """True where the worst plant violates the requirement."""
        return self.margin < 0

    def __str__(self):
        how = f' ({self.error})' if self.error else ''
        return (f"worst plant '{self.variant.label}': margin "
                f"{self.margin:.4g}{how} after {self.evaluations} runs")


def box_variant(values):
    """A `Variant` from factor values (`FACTORS`) and parameter values.

    Parameters
    ----------
    values : dict
        Name to value: names in `systems.FACTORS` are multiples of the
        nominal physical quantities, any other name a parameter override.
    """
    factors = {k: float(x) for k, x in values.items() if k in FACTORS}
    others = {k: float(x) for k, x in values.items() if k not in FACTORS}
    params = {**physical_variant(**factors), **others}
    label = ', '.join(f'{k} x{x:.4g}' if k in FACTORS else f'{k}={x:.4g}'
                      for k, x in values.items())
    return Variant(params, {**factors, **others}, label or 'nominal')


def _check_bounds(bounds):
    if not isinstance(bounds, Mapping) or not bounds:
        raise TypeError("bounds must be a dict of name to (low, high), "
                        "e.g. {'payload': (0, 3)}")
    checked = {}
    for name, pair in bounds.items():
        try:
            low, high = (float(x) for x in pair)
        except (TypeError, ValueError):
            raise TypeError(f"bounds of '{name}' must be two numbers, got "
                            f"{pair!r}") from None
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f"bounds of '{name}' must be finite with low "
                             f"< high, got {pair!r}")
        checked[name] = (low, high)
    return checked


def _grid_points(grid, bounds):
    """Rows of the grid's variants that lie in the box (others nominal)."""
    rows = []
    for variant in grid or ():
        factors = dict(getattr(variant, 'factors', {}))
        row = [factors.pop(name, 1.0) for name in bounds]
        inside = all(lo <= x <= hi for x, (lo, hi)
                     in zip(row, bounds.values(), strict=True))
        if inside and all(x == 1 for x in factors.values()):
            rows.append(row)
    return np.array(rows, dtype=float).reshape(-1, len(bounds))


class _Evaluator:
    """Evaluates a batch of points as one sweep; keeps the history."""

    def __init__(self, loops, requirement, fine, v_fine, names, options):
        self.loops, self.names = loops, names
        self.measure = Margins((('margin', requirement),))
        self.fine, self.v_fine, self.options = fine, v_fine, options
        self.history, self.points, self.batches = [], [], 0

    def variants(self, xs):
        return [box_variant(dict(zip(self.names, x, strict=True)))
                for x in xs]

    def __call__(self, xs):
        # Rounded, so that a grid point the optimizer rescaled is the grid
        # point again (and keys the same record).
        xs = np.round(np.atleast_2d(np.asarray(xs, dtype=float)), DECIMALS)
        options = dict(self.options)
        study = options.pop('study')
        if study is not None:
            study = f'{study}/{self.batches:04d}'
        records = sweep(self.loops, self.variants(xs), self.fine,
                        self.v_fine, measure=self.measure, study=study,
                        progress=False, **options)
        self.batches += 1
        margins = [r['metrics']['margin'] if r['ok'] else -math.inf
                   for r in records]
        self.history += margins
        self.points += [list(x) for x in xs]
        return np.array(margins)

    def map(self, func, population):
        """differential_evolution's ``workers``: the population at once."""
        margins = self(list(population))
        return np.where(np.isneginf(margins), _DIVERGED, margins)


def _requirement(requirement):
    if isinstance(requirement, Requirement):
        return requirement
    raise TypeError(f"requirement must be a systems.requirements "
                    f"Requirement, got {requirement!r:.60}")


def worst_case(loop, requirement, bounds, timepts, v, *, budget=200,
               seed=0, grid=None, method='differential_evolution',
               estimates=None, executor=None, store=None, study=None,
               resolution=RESOLUTION, batch_size=None, options=None,
               **simulate_kwargs):
    """Search a box of factors for the plant with the least margin.

    Parameters
    ----------
    loop : InterconnectedSystem
        The closed loop.
    requirement : Requirement
        Its margin is minimized (`systems.requirements`).
    bounds : dict
        Name to ``(low, high)``: factors of `systems.FACTORS` (``payload``,
        ``friction``, ``resistance``, ...; multiples of nominal) and any
        parameter of the loop by name.
    timepts, v : array_like
        The scenario.
    budget : int, optional
        Most runs to spend; the search's population and generations are
        sized to it (differential evolution: a population of 10 a
        searched name, at least 5, or the grid's points in the box, and
        as many generations as the budget fills).
    seed : int, optional
        The same seed gives the same search, evaluations and result.
    grid : list of Variant, optional
        Variants (with factors) whose points in the box start the search (e.g.
        `systems.studies.variation.study_grid`; the first `budget` of them);
        the rest of the first population is a seeded Latin hypercube.
    method : {'differential_evolution', 'random'}, optional
        ``'random'`` samples the box uniformly, `budget` runs in one
        sweep: the baseline a search should beat.
    estimates, executor, store, batch_size
        As `sweep` takes them, for every evaluation; a store keeps each
        run, so that the same search again reuses them.
    study : str, optional
        Name prefix of the search's studies in the store (one a
        generation: ``'<study>/0000'``, ...).
    resolution : float or None, optional
        Output grid of the margins
        (`systems.requirements.verification.refine`).
    options, **simulate_kwargs
        `simulate`'s options, as `sweep` takes them.

    Returns
    -------
    WorstCase
    """
    options = SimulationOptions.given(options, simulate_kwargs,
                                      'worst_case')
    requirement = _requirement(requirement)
    bounds = _check_bounds(bounds)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    budget = int(budget)
    if budget < 5:
        raise ValueError(f"budget must be at least 5 runs, got {budget}")
    name = getattr(loop, 'name', None) or 'loop'
    check_signals(name, loop, (('margin', requirement),))
    fine, v_fine = refine(timepts, v, resolution)
    names = tuple(bounds)
    evaluate = _Evaluator(
        {name: loop}, requirement, fine, v_fine, names,
        dict(estimates=estimates, executor=executor, store=store,
             study=study, batch_size=batch_size, options=options))
    low, high = np.array(list(bounds.values())).T
    start = _grid_points(grid, bounds)
    grid_margin = None
    rng = np.random.default_rng(seed)
    if method == 'random':
        evaluate(low + rng.random((budget, len(names))) * (high - low))
    else:
        size = min(budget, max(5, 10 * len(names), len(start)))
        start = start[:size]
        fill = qmc.LatinHypercube(d=len(names), rng=rng).random(
            size - len(start)) if size > len(start) else start[:0]
        init = np.vstack([start, low + fill * (high - low)])
        differential_evolution(
            lambda x: 0.0, list(zip(low, high, strict=True)), init=init,
            maxiter=budget // size - 1, tol=0.0, atol=0.0, polish=False,
            updating='deferred', workers=evaluate.map, rng=rng)
        if len(start):
            grid_margin = float(min(evaluate.history[:len(start)]))
    k = int(np.argmin(evaluate.history))
    variant = evaluate.variants([evaluate.points[k]])[0]
    margin, error = _resimulated(loop, requirement, variant, fine, v_fine,
                                 estimates, options)
    return WorstCase(variant, margin, error, len(evaluate.history),
                     tuple(evaluate.history), np.array(evaluate.points),
                     names, grid_margin)


def _resimulated(loop, requirement, variant, fine, v_fine, estimates,
                 options):
    """The margin of one plant, simulated again (not taken from the store).
    """
    if not takes_estimates(loop):
        estimates = None
    try:
        resp = simulate(loop, fine, v_fine, params=dict(variant),
                        estimates=estimates, options=options)
    except SimulationError as error:
        return -math.inf, f'{type(error).__name__}: {error}'
    return requirement.margin(resp), None
