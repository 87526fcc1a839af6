"""Sweeps and physical variations: order, failures, executors, tables."""

import pickle
from concurrent.futures import ProcessPoolExecutor

import control as ct
import numpy as np
import pytest

import systems
from systems import NOMINAL_PHYSICAL, UnknownNameError, sweep

TIMEPTS, V = systems.setpoint_steps([0.5], hold=1.0)
LOOPS = {'pid': systems.pid_loop(),
         'adaptive': systems.adaptive_loop(monitor=False)}


@pytest.fixture(scope='module')
def variants():
    return [systems.physical_variant(payload=2), {'kp': 30.0},
            systems.physical_variant(friction=3)]


@pytest.fixture(scope='module')
def pid_records(variants):
    return sweep({'pid': LOOPS['pid']}, variants, TIMEPTS, V, progress=False)


def test_one_record_per_loop_and_variant_in_order(variants):
    records = sweep(LOOPS, variants[:2], TIMEPTS, V, progress=False)
    assert [(r['loop'], r['params']) for r in records] == [
        ('pid', dict(variants[0])), ('pid', variants[1]),
        ('adaptive', dict(variants[0])), ('adaptive', variants[1])]
    assert records[0]['label'] == 'payload x2'
    assert records[1]['label'] is None
    for record in records:
        assert set(record) == {'loop', 'index', 'label', 'params', 'ok',
                               'error', 'metrics'}
    assert [r['index'] for r in records] == [0, 1, 0, 1]


def test_records_equal_separate_runs(pid_records, variants):
    resp = systems.simulate(LOOPS['pid'], TIMEPTS, V, params=variants[0])
    assert pid_records[0]['metrics'] == systems.metrics(resp)


def _fragile_output(t, x, u, params):
    if params['fragile'] > 0 and t > 0.5:
        raise ArithmeticError('the controller gave up')
    return [5.0 * (u[0] - u[1])]


def test_a_failed_variant_is_recorded_and_the_others_run():
    fragile = ct.nlsys(None, _fragile_output, inputs=['yr', 'theta'],
                       outputs=['i_ref'], params={'fragile': 0.0},
                       name='fragile')
    records = sweep({'fragile': systems.closed_loop(fragile)},
                    [{}, {'fragile': 1.0}, {'kp': 30.0}], TIMEPTS, V,
                    progress=False)
    assert [r['ok'] for r in records] == [True, False, True]
    failed = records[1]
    assert failed['metrics'] is None
    assert failed['error'] == 'ArithmeticError: the controller gave up'


def test_unknown_names_are_refused_before_any_run():
    calls = []

    def measure(resp):
        calls.append(1)
        return {}

    with pytest.raises(UnknownNameError, match="'M0'") as info:
        sweep(LOOPS, [{'kp': 30.0}, {'M0': 1.0}], TIMEPTS, V,
              progress=False, measure=measure)
    assert 'variant 1' in str(info.value)
    assert calls == []


def test_an_executor_gives_the_same_records(pid_records, variants):
    with ProcessPoolExecutor(max_workers=2) as executor:
        pooled = sweep({'pid': LOOPS['pid']}, variants, TIMEPTS, V,
                       executor=executor, progress=False)
    assert pooled == pid_records
    assert pooled[0]['label'] == 'payload x2'


def test_estimates_reach_only_the_loops_with_an_adaptive_law():
    def measure(resp):
        labels = resp.output_labels
        return {'b0_hat0': float(resp.outputs['b0_hat'][0])
                if 'b0_hat' in labels else None}

    records = sweep(LOOPS, [{}], TIMEPTS, V, estimates={'b0': 7.0},
                    progress=False, measure=measure)
    assert [r['ok'] for r in records] == [True, True]
    assert records[1]['metrics']['b0_hat0'] == 7.0


def test_progress_bar_is_shown_on_request(capsys):
    sweep({'pid': LOOPS['pid']}, [{}], TIMEPTS, V, progress=True)
    assert 'sweep' in capsys.readouterr().err


def test_records_round_trip_through_csv(tmp_path, pid_records):
    records = [*pid_records, {'loop': 'x', 'label': None,
                              'params': {'Gamma': np.eye(3)}, 'ok': False,
                              'error': 'ValueError: no', 'metrics': None}]
    path = tmp_path / 'study.csv'
    systems.write_csv(records, path)
    back = systems.read_csv(path)
    assert len(back) == len(records)
    for original, restored in zip(records, back, strict=True):
        assert restored['loop'] == original['loop']
        assert restored['label'] == original['label']
        assert restored['ok'] == original['ok']
        assert restored['error'] == original['error']
        assert restored['metrics'] == original['metrics']
        assert set(restored['params']) == set(original['params'])
    np.testing.assert_array_equal(back[-1]['params']['Gamma'], np.eye(3))


def test_dataframe_needs_pandas_and_says_so(pid_records):
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match='pandas'):
            systems.to_dataframe(pid_records)
    else:
        frame = systems.to_dataframe(pid_records)
        assert list(frame['loop']) == ['pid'] * 3


def test_physical_variant_scales_the_physical_quantities():
    heavy = systems.physical_variant(payload=2, friction=3, resistance=1.2)
    assert heavy == systems.plant_parameters(
        M0=2 * NOMINAL_PHYSICAL['M0'], B0=3 * NOMINAL_PHYSICAL['B0'],
        R=1.2 * NOMINAL_PHYSICAL['R'])
    assert heavy.factors == {'payload': 2, 'friction': 3, 'resistance': 1.2}
    assert heavy.label == 'payload x2, friction x3, resistance x1.2'
    assert systems.physical_variant().label == 'nominal'
    magnet = systems.physical_variant(torque_constant=0.8)
    assert magnet['b0'] == pytest.approx(0.8 * systems.NOMINAL_PLANT['b0'])
    assert magnet['a3'] == pytest.approx(0.8 * systems.NOMINAL_PLANT['a3'])


def test_variants_survive_pickling():
    variant = systems.physical_variant(payload=0)
    back = pickle.loads(pickle.dumps(variant))
    assert back == variant and back.label == variant.label


@pytest.mark.parametrize('factors, error', [
    ({'mass': 2}, UnknownNameError), ({'payload': -1}, ValueError),
    ({'friction': float('nan')}, ValueError)])
def test_physical_variant_refuses_bad_factors(factors, error):
    with pytest.raises(error, match=repr(next(iter(factors)))):
        systems.physical_variant(**factors)


def test_grid_is_the_full_product_in_order():
    grid = systems.physical_grid(payload=[0, 1, 3], friction=[0.5, 5])
    assert [v.factors for v in grid] == [
        {'payload': p, 'friction': f} for p in (0, 1, 3) for f in (0.5, 5)]


def test_random_variants_are_seeded_and_within_range():
    first = systems.random_variants(5, seed=3, payload=(0, 3),
                                    resistance=(0.7, 1.3))
    again = systems.random_variants(5, seed=3, payload=(0, 3),
                                    resistance=(0.7, 1.3))
    other = systems.random_variants(5, seed=4, payload=(0, 3),
                                    resistance=(0.7, 1.3))
    assert first == again and first != other
    for variant in first:
        assert 0 <= variant.factors['payload'] <= 3
        assert 0.7 <= variant.factors['resistance'] <= 1.3
    with pytest.raises(ValueError, match="'payload'"):
        systems.random_variants(2, payload=(3, 1))


def test_invalid_values_are_refused_before_any_run():
    with pytest.raises(ValueError, match="variant 1 .*'kp'"):
        sweep(LOOPS, [{}, {'kp': 0.0}], TIMEPTS, V, progress=False)


class Counting:
    """A measure that counts its calls and can interrupt one of them."""

    def __init__(self, interrupt_at=None):
        self.calls, self.interrupt_at = 0, interrupt_at

    def __call__(self, resp):
        self.calls += 1
        if self.calls == self.interrupt_at:
            raise KeyboardInterrupt      # as Ctrl-C would, mid-sweep
        return {'final_theta': float(resp.outputs['theta'][-1])}


RESUME_VARIANTS = [{'kp': 20.0}, {'kp': 25.0}, {'kp': 30.0}]


def test_an_interrupted_sweep_resumes_from_its_record_file(tmp_path):
    path = tmp_path / 'records.jsonl'
    loops = {'pid': LOOPS['pid']}
    interrupted = Counting(interrupt_at=2)
    with pytest.raises(KeyboardInterrupt):
        sweep(loops, RESUME_VARIANTS, TIMEPTS, V, progress=False,
              measure=interrupted, record_file=path)
    assert len(path.read_text().splitlines()) == 1      # the finished one

    resumed = Counting()
    records = sweep(loops, RESUME_VARIANTS, TIMEPTS, V, progress=False,
                    measure=resumed, record_file=path)
    assert resumed.calls == 2                    # only what was missing
    assert [r['params'] for r in records] == RESUME_VARIANTS
    assert all(r['ok'] for r in records)

    again = Counting()
    assert sweep(loops, RESUME_VARIANTS, TIMEPTS, V, progress=False,
                 measure=again, record_file=path) == records
    assert again.calls == 0

    fresh = sweep(loops, RESUME_VARIANTS, TIMEPTS, V, progress=False,
                  measure=Counting())
    assert [r['metrics'] for r in fresh] == [r['metrics'] for r in records]


def test_a_line_cut_short_by_an_interruption_runs_again(tmp_path):
    path = tmp_path / 'records.jsonl'
    loops = {'pid': LOOPS['pid']}
    sweep(loops, RESUME_VARIANTS[:2], TIMEPTS, V, progress=False,
          measure=Counting(), record_file=path)
    lines = path.read_text().splitlines()
    path.write_text(lines[0] + '\n' + lines[1][:20])
    counting = Counting()
    sweep(loops, RESUME_VARIANTS[:2], TIMEPTS, V, progress=False,
          measure=counting, record_file=path)
    assert counting.calls == 1


def test_a_record_file_of_another_study_is_refused(tmp_path):
    path = tmp_path / 'records.jsonl'
    loops = {'pid': LOOPS['pid']}
    sweep(loops, RESUME_VARIANTS[:1], TIMEPTS, V, progress=False,
          measure=Counting(), record_file=path)
    with pytest.raises(ValueError, match='another study'):
        sweep(loops, [{'kp': 99.0}], TIMEPTS, V, progress=False,
              measure=Counting(), record_file=path)


def test_records_are_written_as_they_finish_with_an_executor(tmp_path):
    path = tmp_path / 'records.jsonl'
    with ProcessPoolExecutor(max_workers=2) as executor:
        records = sweep({'pid': LOOPS['pid']}, RESUME_VARIANTS, TIMEPTS, V,
                        progress=False, executor=executor, record_file=path)
    assert len(path.read_text().splitlines()) == 3
    assert [r['index'] for r in records] == [0, 1, 2]


def _kill_own_worker(resp):
    """A measure that kills the worker process for one variant."""
    import os
    import signal
    if resp.params and resp.params.get('kp') == 25.0:
        os.kill(os.getpid(), signal.SIGKILL)
    return {'final_theta': float(resp.outputs['theta'][-1])}


def test_a_killed_worker_loses_no_finished_record(tmp_path):
    from concurrent.futures.process import BrokenProcessPool
    path = tmp_path / 'records.jsonl'
    loops = {'pid': LOOPS['pid']}
    with pytest.raises(BrokenProcessPool):
        with ProcessPoolExecutor(max_workers=1) as executor:
            sweep(loops, RESUME_VARIANTS, TIMEPTS, V, progress=False,
                  executor=executor, measure=_kill_own_worker,
                  record_file=path)
    finished = path.read_text().splitlines()
    assert len(finished) == 1                 # kp = 20 ran before the kill
    resumed = Counting()
    records = sweep(loops, RESUME_VARIANTS, TIMEPTS, V, progress=False,
                    measure=resumed, record_file=path)
    assert resumed.calls == 2
    assert [r['params'] for r in records] == RESUME_VARIANTS
