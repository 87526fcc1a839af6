"""Variants integrated together: the same answers and errors as apart."""

from concurrent.futures import ProcessPoolExecutor

import control as ct
import numpy as np
import pytest

import systems
from systems import DivergenceError, UnknownNameError, simulate_batch
from systems.simulation import guard, numpy_path

from .conftest import scaled_difference

TIMEPTS, V = systems.setpoint_steps([1.0, 0.5], hold=1.0)
ESTIMATES = {key: systems.NOMINAL_PLANT[key] / 2 for key in ('a1', 'a2',
                                                             'b0')}
VARIANTS = [*systems.random_variants(5, seed=4, payload=(0.0, 3.0),
                                     friction=(0.5, 3.0)),
            {'kp': 30.0}]


def assert_metrics_close(got, expected):
    """Metrics equal to the solver's tolerance (rtol 1e-8 on the states)."""
    assert set(got) == set(expected)
    for key, value in expected.items():
        assert got[key] == pytest.approx(value, rel=1e-5, abs=1e-7), key


#: The two paths of a batch: compiled (variants run apart, CVODE) and
#: the numpy fast path (variants integrated together, LSODA).
METHODS = pytest.mark.parametrize('method', [None, 'LSODA'],
                                  ids=['compiled', 'numpy batch'])


@pytest.fixture(scope='module', params=[None, 'LSODA'],
                ids=['compiled', 'numpy batch'])
def adaptive_batch(request):
    loop = systems.adaptive_loop()
    return loop, request.param, simulate_batch(
        loop, TIMEPTS, V, VARIANTS, estimates=ESTIMATES,
        batch_size=len(VARIANTS), solve_ivp_method=request.param)


def test_each_response_is_the_one_simulate_gives(adaptive_batch):
    loop, method, batch = adaptive_batch
    for variant, resp in zip(VARIANTS, batch, strict=True):
        alone = systems.simulate(loop, TIMEPTS, V, params=dict(variant),
                                 estimates=ESTIMATES,
                                 solve_ivp_method=method)
        assert resp.output_labels == alone.output_labels
        assert resp.params == dict(variant)
        np.testing.assert_allclose(resp.outputs['theta'],
                                   alone.outputs['theta'], atol=1e-6)
        assert_metrics_close(systems.metrics(resp), systems.metrics(alone))


@METHODS
def test_a_diverging_variant_gets_its_own_error_and_the_others_finish(
        method):
    loop = systems.adaptive_loop(monitor=False)
    variants = [{}, {'sign_b0': -1.0}, {'kp': 30.0}]
    results = simulate_batch(loop, TIMEPTS, V, variants, batch_size=3,
                             return_exceptions=True, solve_ivp_method=method)
    assert isinstance(results[1], DivergenceError)
    with pytest.raises(DivergenceError) as alone:
        systems.simulate(loop, TIMEPTS, V, params=variants[1],
                         solve_ivp_method=method)
    assert str(results[1]) == str(alone.value)
    for k in (0, 2):
        assert_metrics_close(
            systems.metrics(results[k]),
            systems.metrics(systems.simulate(loop, TIMEPTS, V,
                                             params=variants[k],
                                             solve_ivp_method=method)))
    with pytest.raises(DivergenceError, match='diverged'):
        simulate_batch(loop, TIMEPTS, V, variants, batch_size=3,
                       solve_ivp_method=method)


def test_bad_variants_are_refused_before_any_run_with_their_index():
    loop = systems.pid_loop()
    with pytest.raises(UnknownNameError, match='variant 1'):
        simulate_batch(loop, TIMEPTS, V, [{}, {'kq': 1.0}])
    with pytest.raises(ValueError, match='variant 0.*kp'):
        simulate_batch(loop, TIMEPTS, V, [{'kp': -1.0}])
    with pytest.raises(UnknownNameError, match='state'):
        simulate_batch(loop, TIMEPTS, V, [{}], state_bounds={'arm_q': 1.0})
    with pytest.raises(ValueError, match='events'):
        simulate_batch(loop, TIMEPTS, V, [{}],
                       solve_ivp_kwargs={'events': lambda t, x: 1.0})
    with pytest.raises(ValueError, match='timepts'):
        simulate_batch(loop, TIMEPTS[::-1], V, [{}])


def test_sweep_integrates_variants_together_or_apart_alike():
    loop = systems.adaptive_loop(monitor=False)
    loops = {'adaptive': loop}
    together = systems.sweep(loops, VARIANTS, TIMEPTS, V,
                             estimates=ESTIMATES, progress=False)
    apart = systems.sweep(loops, VARIANTS, TIMEPTS, V, estimates=ESTIMATES,
                          progress=False, batch_size=1)
    chunks = systems.sweep(loops, VARIANTS, TIMEPTS, V, estimates=ESTIMATES,
                           progress=False, batch_size=4)
    for a, b, c in zip(together, apart, chunks, strict=True):
        assert a['ok'] and b['ok'] and c['ok']
        assert a['params'] == b['params'] == c['params']
        assert_metrics_close(a['metrics'], b['metrics'])
        assert_metrics_close(c['metrics'], b['metrics'])


def test_sweep_batches_in_the_workers_of_an_executor():
    loops = {'pid': systems.pid_loop()}
    with ProcessPoolExecutor(max_workers=2) as executor:
        records = systems.sweep(loops, VARIANTS, TIMEPTS, V, progress=False,
                                executor=executor, batch_size=3)
    assert [r['index'] for r in records] == list(range(len(VARIANTS)))
    apart = systems.sweep(loops, VARIANTS, TIMEPTS, V, progress=False,
                          batch_size=1)
    for a, b in zip(records, apart, strict=True):
        assert_metrics_close(a['metrics'], b['metrics'])


@pytest.mark.parametrize('batch_size, error', [
    (0, ValueError), (-1, ValueError), (2.5, TypeError)])
def test_sweep_refuses_a_batch_size_that_is_not_a_positive_integer(
        batch_size, error):
    with pytest.raises(error, match='batch_size'):
        systems.sweep({'pid': systems.pid_loop()}, [{}], TIMEPTS, V,
                      progress=False, batch_size=batch_size)


# -- the variant axis: one array per scalar that differs --------------------

TIGHT = {'solve_ivp_method': 'LSODA',
         'solve_ivp_kwargs': {'rtol': 1e-10, 'atol': 1e-12}}


def gamma(g, form):
    """An adaptation gain of size g: a scalar, or a full SPD matrix."""
    if form == 'scalar':
        return g
    return [[g, 0.1 * g, 0.0], [0.1 * g, 0.8 * g, 0.05],
            [0.0, 0.05, 1.2 * g]]


@pytest.fixture(scope='module')
def monitored():
    loop = systems.adaptive_loop()
    return numpy_path.numpy_loop(loop), half_estimates(loop)


@pytest.mark.parametrize('form', ['scalar', 'matrix'])
@pytest.mark.parametrize('count', [1, 2, 3, 4, 64])
def test_each_variant_of_a_batch_gets_its_own_gain(monitored, count, form):
    # A batch of three scalar gains must not be read as one diagonal
    # 3-vector gain: each variant equals its run alone to 1e-8 relative.
    compiled, x0 = monitored
    horizon = 1.0 if count < 64 else 0.3
    timepts = np.linspace(0, horizon, int(100 * horizon) + 1)
    variants = [{'Gamma': gamma(1.0 + 0.3 * k / (1 + count // 8), form),
                 'gamma_p': 1.0 + 0.01 * k} for k in range(count)]
    batch = compiled.simulate_batch(timepts, 1.0, x0, variants,
                                    batch_size=count, **TIGHT)
    assert [e['variants'] for e in compiled.batch_log] == [list(range(count))]
    alone = [compiled.simulate(timepts, 1.0, x0, params=v, **TIGHT)
             for v in variants]
    for a, b in zip(alone, batch, strict=True):
        assert scaled_difference(a.x, b.x) <= 1e-8
        assert scaled_difference(a.y, b.y) <= 1e-8
    # The gains make a difference far above that: a variant given another
    # one's gain would fail the comparison.
    for a, b in zip(alone[:-1], alone[1:], strict=True):
        assert scaled_difference(a.x, b.x) > 1e-5


def test_batches_follow_a_fixed_rule_and_give_the_same_bits():
    compiled = numpy_path.numpy_loop(systems.pid_loop())
    timepts = np.linspace(0, 0.5, 51)
    variants = [{'pid_kp': 5.0 + k} for k in range(5)]
    first = compiled.simulate_batch(timepts, 1.0, 0.0, variants,
                                    batch_size=2, **TIGHT)
    assert [e['variants'] for e in compiled.batch_log] == [[0, 1], [2, 3],
                                                           [4]]
    again = compiled.simulate_batch(timepts, 1.0, 0.0, variants,
                                    batch_size=2, **TIGHT)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.y, b.y)
    compiled.simulate_batch(timepts, 1.0, 0.0, variants, **TIGHT)
    assert [e['variants'] for e in compiled.batch_log] == [list(range(5))]

# -- the numpy path's batches (numpy_path.NumpyLoop.simulate_batch) -------

SHORT, SHORT_V = systems.setpoint_steps([1.0, 0.5], hold=0.5)
LSODA = {'solve_ivp_method': 'LSODA',
         'solve_ivp_kwargs': {'rtol': 1e-8, 'atol': 1e-10}}


def half_estimates(loop):
    """Zero, but the adaptive law's estimates at half the true values."""
    return systems.initial_state(
        loop, ESTIMATES if systems.takes_estimates(loop) else None)


@pytest.mark.filterwarnings('ignore:invalid value:RuntimeWarning')
def test_a_batch_equals_separate_runs_and_isolates_a_failure():
    loop = systems.pid_loop()
    compiled = numpy_path.numpy_loop(loop)
    variants = [systems.physical_variant(payload=2), {'kp': 30.0},
                {'pid_tf': 0.0},            # 0/0 in the PID filter: fails
                systems.physical_variant(friction=3, resistance=1.2)]
    x0 = half_estimates(loop)
    batch = compiled.simulate_batch(SHORT, SHORT_V, x0, variants, batch_size=4,
                                    return_exceptions=True, **LSODA)
    # Alone, the failing variant gets python-control's own error.
    with pytest.raises(ZeroDivisionError):
        ct.input_output_response(loop, SHORT, SHORT_V, x0, params=variants[2],
                                 **LSODA)
    assert isinstance(batch[2], ZeroDivisionError)
    for k in (0, 1, 3):
        alone = compiled.simulate(SHORT, SHORT_V, x0, params=dict(variants[k]),
                                  **LSODA)
        assert batch[k].params == dict(variants[k])
        assert batch[k].output_labels == alone.output_labels
        assert scaled_difference(alone.y, batch[k].y) <= 1e-6
        expected, got = systems.metrics(alone), systems.metrics(batch[k])
        for key, value in expected.items():
            assert got[key] == pytest.approx(value, rel=1e-6, abs=1e-9), key
    outcomes = [(e['variants'], e['outcome']) for e in compiled.batch_log]
    assert outcomes[0] == ([0, 1, 2, 3], 'failed')
    assert outcomes[-1][1] == 'done'
    with pytest.raises(ZeroDivisionError):
        compiled.simulate_batch(SHORT, SHORT_V, x0, variants[2:3], **LSODA)


def test_a_batch_of_the_adaptive_loop_matches_python_control():
    loop = systems.adaptive_loop()
    variants = systems.random_variants(3, seed=2, payload=(0.5, 2.0),
                                       friction=(0.5, 2.0))
    x0 = half_estimates(loop)
    compiled = numpy_path.numpy_loop(loop)
    batch = compiled.simulate_batch(SHORT, SHORT_V, x0, variants, **LSODA)
    reference = ct.input_output_response(
        loop, SHORT, SHORT_V, x0, t_eval=SHORT, params=dict(variants[1]),
        **LSODA)
    assert scaled_difference(reference.y, batch[1].y) <= 1e-6
    # A fixed rule: the three variants together, once.
    assert [(e['variants'], e['outcome']) for e in compiled.batch_log] \
        == [([0, 1, 2], 'done')]
    # The same call, the same bits.
    again = compiled.simulate_batch(SHORT, SHORT_V, x0, variants, **LSODA)
    for a, b in zip(batch, again, strict=True):
        np.testing.assert_array_equal(a.y, b.y)


@pytest.mark.parametrize('batch_size, error', [
    (0, ValueError), (-1, ValueError), (2.5, TypeError), (True, TypeError)])
def test_a_batch_size_that_is_not_a_positive_integer_is_refused(batch_size,
                                                                error):
    compiled = numpy_path.numpy_loop(systems.pid_loop())
    with pytest.raises(error, match='batch_size'):
        compiled.simulate_batch(SHORT, SHORT_V, 0.0, [{}],
                                batch_size=batch_size)


def _refuses_a_start_off_zero(t, X):
    """Checks the initial angles: a batch names its variants at fault."""
    if t > 0:
        return
    off = np.flatnonzero(X[:, THETA] != 0.0)
    if off.size and X.shape[0] > 1:
        raise guard.VariantsFailedError(off, "starts off zero")
    if off.size:
        raise ArithmeticError("this variant starts off zero")


THETA = systems.pid_loop().state_labels.index('arm_theta')


def test_a_batch_step_check_names_the_variants_at_fault():
    loop = systems.pid_loop()
    compiled = numpy_path.numpy_loop(loop)
    # The variants differ in their initial angle only: 0, 0.1, 0.
    x0 = np.zeros((3, loop.nstates))
    x0[1, THETA] = 0.1
    results = compiled.simulate_batch(
        SHORT, SHORT_V, x0, [{}, {}, {}], batch_size=3, return_exceptions=True,
        new_step_check=lambda: _refuses_a_start_off_zero, **LSODA)
    assert isinstance(results[1], ArithmeticError)
    assert not isinstance(results[0], Exception)
    assert not isinstance(results[2], Exception)
    log = compiled.batch_log
    assert log[0]['outcome'] == 'failed' and log[1]['variants'] == [1]
