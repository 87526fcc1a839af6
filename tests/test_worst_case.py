"""systems.worst_case: the search finds the failing plant the grid misses."""

import math

import numpy as np
import pytest

import systems
from systems.errors import UnknownNameError
from systems.requirements import peak
from systems.requirements.verification import RESOLUTION
from systems.requirements.worst_plant import box_variant
from systems.studies.variation import study_grid

#: The first pass of the study's scenario (0.5, 2.5, -1 rad, 3 s each),
#: where the adaptive loop's largest current is asked for.
T, V = systems.setpoint_steps([0.5, 2.5, -1.0], 3.0)
BOX = {'payload': (0, 3), 'friction': (0.5, 5), 'resistance': (0.7, 1.3)}
LIMIT = peak('i', 16.2)
#: The search of the 100 evaluations and the tests that read it.
many_runs = pytest.mark.many_runs


@pytest.fixture(scope='module')
def loop():
    return systems.adaptive_loop(monitor=False)


@pytest.fixture(scope='module')
def search(loop, tmp_path_factory):
    store = tmp_path_factory.mktemp('search') / 'search.db'
    # batch_size=1: each run alone, as `simulate` runs it, so that the
    # history equals separate runs exactly on every path (numpy-path
    # batches agree with them to the solver's tolerance only).
    result = systems.worst_case(loop, LIMIT, BOX, T, V, budget=100, seed=1,
                                grid=study_grid(), store=store, batch_size=1)
    return store, result


@many_runs
def test_the_grid_passes_and_the_search_finds_a_failing_plant(loop, search):
    grid = systems.verify({'adaptive': loop}, study_grid(), T, V,
                          {'current': LIMIT}, batch_size=1)
    assert grid.passed, grid.summary()
    result = search[1]
    print(result, f'(grid: {grid.margins.min():.3f} A)')
    assert result.failed and result.margin < 0 < grid.margins.min()
    # Started from the grid: its 21 points are the first evaluations.
    assert result.grid_margin == pytest.approx(grid.margins.min(), abs=0)
    assert np.array_equal(result.history[:21], grid.margins[0, :, 0])


@many_runs
def test_the_margin_is_re_simulated_and_the_variant_named(loop, search):
    result = search[1]
    assert set(result.variant.factors) == set(BOX)
    for name, (low, high) in BOX.items():
        assert low <= result.variant.factors[name] <= high
    # As the search simulates it: resolved at its solver's steps (CVODE),
    # or on the grid refined to the resolution (the other routes).
    resp = systems.simulate(loop, T, V, params=dict(result.variant),
                            resolve_extremes=RESOLUTION)
    assert result.margin == LIMIT.margin(resp) == min(result.history)
    assert result.evaluations == len(result.history) <= 100
    assert result.points.shape == (result.evaluations, 3)


@many_runs
def test_the_same_seed_gives_the_same_search_from_the_store(loop, search):
    store, first = search
    again = systems.worst_case(loop, LIMIT, BOX, T, V, budget=100, seed=1,
                               grid=study_grid(), store=store, batch_size=1)
    assert again.history == first.history
    assert again.variant == first.variant
    assert np.array_equal(again.points, first.points)
    # Each generation is a study of the store, every run kept.
    records = systems.load_records(store)
    assert len(records) == first.evaluations


def test_random_sampling_spends_the_budget_in_the_box(loop):
    result = systems.worst_case(loop, LIMIT, {'payload': (0, 3)}, T, V,
                                budget=8, seed=3, method='random')
    assert result.evaluations == 8 and result.grid_margin is None
    assert np.all((result.points >= 0) & (result.points <= 3))


def test_any_parameter_by_name_and_a_diverging_plant():
    # A plant whose b0 has the sign opposite to the law's: it diverges,
    # margin -inf, the error kept.
    loop = systems.adaptive_loop(monitor=False)
    result = systems.worst_case(loop, LIMIT, {'b0': (-60, -40)}, T, V,
                                budget=5, method='random', resolution=None)
    assert result.margin == -math.inf and result.failed
    assert result.error.startswith('DivergenceError')
    assert all(m == -math.inf for m in result.history)


def test_box_variants_mix_factors_and_parameters():
    variant = box_variant({'payload': 2.0, 'kp': 30.0})
    assert variant.factors == {'payload': 2.0, 'kp': 30.0}
    assert variant['kp'] == 30.0
    assert variant['a2'] == systems.physical_variant(payload=2.0)['a2']
    assert variant.label == 'payload x2, kp=30'
    # Every searched value is named, a factor at 1 too.
    assert box_variant({'payload': 1.0, 'kp': 30.0}).label == \
        'payload x1, kp=30'


def test_bad_arguments_are_refused_before_any_run(loop):
    with pytest.raises(ValueError, match='low < high'):
        systems.worst_case(loop, LIMIT, {'payload': (3, 0)}, T, V)
    with pytest.raises(TypeError, match='bounds'):
        systems.worst_case(loop, LIMIT, [('payload', 0, 3)], T, V)
    with pytest.raises(ValueError, match='method'):
        systems.worst_case(loop, LIMIT, BOX, T, V, method='annealing')
    with pytest.raises(ValueError, match='budget'):
        systems.worst_case(loop, LIMIT, BOX, T, V, budget=2)
    with pytest.raises(TypeError, match='Requirement'):
        systems.worst_case(loop, 'peak', BOX, T, V)
    with pytest.raises(UnknownNameError, match='kpp'):
        systems.worst_case(loop, LIMIT, {'kpp': (1, 2)}, T, V, budget=5,
                           method='random')


def test_a_grid_within_the_budget_starts_the_search(loop):
    # Payload alone: the grid's three variants are the first runs, as
    # given; the budget's other two fill in.
    grid = systems.physical_grid(payload=[0, 2, 3])
    result = systems.worst_case(loop, LIMIT, {'payload': (0, 3)}, T, V,
                                budget=5, grid=grid, resolution=None)
    assert result.evaluations == 5
    assert list(result.points[:3, 0]) == [0, 2, 3]
    assert result.grid_margin == min(result.history[:3])
    # A grid larger than the budget is refused, not cut to the budget's
    # first variants (it used to be).
    with pytest.raises(ValueError, match='more than budget=5'):
        systems.worst_case(loop, LIMIT, {'payload': (0, 3)}, T, V,
                           budget=5, grid=study_grid()[:6])
