"""The worst plant in a box of factors: searched, not only sampled.

Sampling a grid cannot guarantee the worst case (MATLAB's Robust Control
Toolbox says as much of ``robstab``); a falsifier (S-TaLiRo, Breach,
PSY-TaLiRo) searches the parameter box for the least robustness with a
global optimizer.  `worst_case` does so with scipy's differential
evolution, started from a grid, every evaluation going through
`systems.sweep` (one sweep a generation: executor, store, resumable).
The margin of the plant it returns is re-simulated, not the optimizer's
number.  The margins are evaluated where `systems.verify` evaluates
them (at the solver's steps on CVODE, else on the output grid refined
to `resolution`: `systems.requirements.verification.margin_grid`).

The search compares with the grid as given (`systems.requirements.box`:
a grid variant the box cannot hold is refused before any run, never
dropped).  An error raised inside the search reaches the caller as it
was raised (scipy would turn one of a generation into its own
`RuntimeError`).
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from systems.errors import SimulationError
from systems.loops.initial import takes_estimates
from systems.loops.variations import Variant
from systems.requirements.box import (
    box_variant,
    check_bounds,
    check_names,
    grid_start,
)
from systems.requirements.kinds import Margins, Requirement
from systems.requirements.verification import (
    RESOLUTION,
    check_signals,
    margin_grid,
)
from systems.simulation.options import SimulationOptions
from systems.simulation.simulator import simulate
from systems.sweeps.sweep import sweep

__all__ = ['worst_case', 'WorstCase', 'box_variant', 'METHODS']

#: Search methods: scipy's differential evolution, and uniform random
#: sampling of the box at the same budget (the baseline); both start
#: from the grid where one is given.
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
        The least margin over the grid's variants, where a grid started
        the search: its first evaluations are the grid's plants as given.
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


class _GenerationError(Exception):
    """An error of a generation, carried past scipy (which turns a
    `TypeError` or `ValueError` of its map into its own `RuntimeError`).
    """

    def __init__(self, error):
        super().__init__(error)
        self.error = error


class _Evaluator:
    """Evaluates a batch of points as one sweep; keeps the history.

    A point within rescaling error of a grid point (`exact`) is
    evaluated at the grid point itself.
    """

    def __init__(self, loops, requirement, fine, v_fine, names, options,
                 exact):
        self.loops, self.names, self.exact = loops, names, exact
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
        for row in self.exact:
            xs[np.all(np.abs(xs - row) <= 1e-9 * (1 + np.abs(row)),
                      axis=1)] = row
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
        try:
            margins = self(list(population))
        except Exception as error:
            raise _GenerationError(error) from None
        return np.where(np.isneginf(margins), _DIVERGED, margins)


def _sampled(evaluate, low, high, start, budget, rng):
    """Uniform random sampling: the grid's points, then the rest of the
    budget in the box, in one sweep."""
    fill = low + rng.random((budget - len(start), len(low))) * (high - low)
    evaluate(np.vstack([start, fill]))


def _evolved(evaluate, low, high, start, budget, rng):
    """Differential evolution from the grid's points and a seeded Latin
    hypercube, a sweep a generation; an error of a generation raised as
    it was raised."""
    size = min(budget, max(5, 10 * len(low), len(start)))
    fill = qmc.LatinHypercube(d=len(low), rng=rng).random(size - len(start))
    init = np.vstack([start, low + fill * (high - low)])
    try:
        differential_evolution(
            lambda x: 0.0, list(zip(low, high, strict=True)), init=init,
            maxiter=budget // size - 1, tol=0.0, atol=0.0, polish=False,
            updating='deferred', workers=evaluate.map, rng=rng)
    except _GenerationError as stopped:
        error = stopped.error
    else:
        return
    raise error


#: Each method's search.
_SEARCHES = {'differential_evolution': _evolved, 'random': _sampled}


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
        ``friction``, ``resistance``, ...; multiples of nominal, 0 or
        more) and any parameter of the loop by name.
    timepts, v : array_like
        The scenario.
    budget : int, optional
        Most runs to spend; the search's population and generations are
        sized to it (differential evolution: a population of 10 a
        searched name, at least 5, or the grid's variants, and as many
        generations as the budget fills).
    seed : int, optional
        The same seed gives the same search, evaluations and result.
    grid : list of Variant, optional
        Variants that start the search, as given (e.g.
        `systems.studies.variation.study_grid`; at most `budget`): the
        first evaluations, whose least margin is ``grid_margin``.  A
        searched name a variant does not set takes the loop's value (a
        factor: nominal); every variant must lie in the box, and set no
        name the box does not search otherwise than the box's plant has
        it (else `ValueError`, naming them).  With differential evolution
        the rest of the first population is a seeded Latin hypercube.
    method : {'differential_evolution', 'random'}, optional
        ``'random'`` runs the grid's variants and samples the rest of the
        box uniformly, `budget` runs in one sweep: the baseline a search
        should beat.
    estimates, executor, store, batch_size
        As `sweep` takes them, for every evaluation; a store keeps each
        run, so that the same search again reuses them.
    study : str, optional
        Name prefix of the search's studies in the store (one a
        generation: ``'<study>/0000'``, ...).
    resolution : float or None, optional
        Where the margins are evaluated, as `systems.verify` takes it
        (the solver's steps on CVODE, else a grid refined to it;
        `systems.requirements.verification.margin_grid`).
    options, **simulate_kwargs
        `simulate`'s options, as `sweep` takes them.

    Returns
    -------
    WorstCase

    Raises
    ------
    UnknownNameError
        Before any run, for a name of `bounds` that is neither a factor
        nor a parameter of the loop (naming both kinds, suggesting the
        closest).
    TypeError, ValueError
        Before any run, for bad bounds (a factor's below 0), method,
        budget, requirement or grid (see `grid`).
    Exception
        An error raised during the search (by `sweep`: a value a block
        refuses, a store that cannot be written, ...) as it was raised,
        whichever the method.
    """
    options = SimulationOptions.given(options, simulate_kwargs,
                                      'worst_case')
    requirement = _requirement(requirement)
    bounds = check_bounds(bounds)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    budget = int(budget)
    if budget < 5:
        raise ValueError(f"budget must be at least 5 runs, got {budget}")
    name = getattr(loop, 'name', None) or 'loop'
    check_names(loop, name, bounds)
    check_signals(name, loop, (('margin', requirement),))
    start = grid_start(loop, grid, bounds, budget)
    fine, v_fine, options = margin_grid([loop], timepts, v, resolution,
                                        options, 'worst_case')
    names = tuple(bounds)
    evaluate = _Evaluator(
        {name: loop}, requirement, fine, v_fine, names,
        dict(estimates=estimates, executor=executor, store=store,
             study=study, batch_size=batch_size, options=options), start)
    low, high = np.array(list(bounds.values())).T
    _SEARCHES[method](evaluate, low, high, start, budget,
                      np.random.default_rng(seed))
    grid_margin = float(min(evaluate.history[:len(start)])) \
        if len(start) else None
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
