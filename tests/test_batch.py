"""Variants integrated together: the same answers and errors as apart."""

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import systems
from systems import DivergenceError, UnknownNameError, simulate_batch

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


@pytest.fixture(scope='module')
def adaptive_batch():
    loop = systems.adaptive_loop()
    return loop, simulate_batch(loop, TIMEPTS, V, VARIANTS,
                                estimates=ESTIMATES, batch_size=len(VARIANTS))


def test_each_response_is_the_one_simulate_gives(adaptive_batch):
    loop, batch = adaptive_batch
    for variant, resp in zip(VARIANTS, batch, strict=True):
        alone = systems.simulate(loop, TIMEPTS, V, params=dict(variant),
                                 estimates=ESTIMATES)
        assert resp.output_labels == alone.output_labels
        assert resp.params == dict(variant)
        np.testing.assert_allclose(resp.outputs['theta'],
                                   alone.outputs['theta'], atol=1e-6)
        assert_metrics_close(systems.metrics(resp), systems.metrics(alone))


def test_a_diverging_variant_gets_its_own_error_and_the_others_finish():
    loop = systems.adaptive_loop(monitor=False)
    variants = [{}, {'sign_b0': -1.0}, {'kp': 30.0}]
    results = simulate_batch(loop, TIMEPTS, V, variants, batch_size=3,
                             return_exceptions=True)
    assert isinstance(results[1], DivergenceError)
    with pytest.raises(DivergenceError) as alone:
        systems.simulate(loop, TIMEPTS, V, params=variants[1])
    assert str(results[1]) == str(alone.value)
    for k in (0, 2):
        assert_metrics_close(
            systems.metrics(results[k]),
            systems.metrics(systems.simulate(loop, TIMEPTS, V,
                                             params=variants[k])))
    with pytest.raises(DivergenceError, match='diverged'):
        simulate_batch(loop, TIMEPTS, V, variants, batch_size=3)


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


def test_sweep_batches_in_the_workers_of_an_executor(tmp_path):
    path = tmp_path / 'records.jsonl'
    loops = {'pid': systems.pid_loop()}
    with ProcessPoolExecutor(max_workers=2) as executor:
        records = systems.sweep(loops, VARIANTS, TIMEPTS, V, progress=False,
                                executor=executor, batch_size=3,
                                record_file=path)
    assert [r['index'] for r in records] == list(range(len(VARIANTS)))
    assert len(path.read_text().splitlines()) == len(VARIANTS)
    apart = systems.sweep(loops, VARIANTS, TIMEPTS, V, progress=False,
                          batch_size=1)
    for a, b in zip(records, apart, strict=True):
        assert_metrics_close(a['metrics'], b['metrics'])


@pytest.mark.parametrize('batch_size', [0, 2.5, -1])
def test_sweep_refuses_a_batch_size_that_is_not_a_positive_integer(
        batch_size):
    with pytest.raises(ValueError, match='batch_size'):
        systems.sweep({'pid': systems.pid_loop()}, [{}], TIMEPTS, V,
                      progress=False, batch_size=batch_size)
