"""Sweeps: order, results and failures, checks before the first run,
executors, progress, physical variations."""

import concurrent.futures as cf
import multiprocessing
import os
import pickle
import signal
import time
from concurrent.futures import ProcessPoolExecutor

import control as ct
import nbformat
import numpy as np
import pytest

import systems
from systems import (
    NOMINAL_PHYSICAL,
    IncompleteSweepError,
    MeasureError,
    UnknownNameError,
    load_records,
    sweep,
)
from systems.sweeps.records import RECORD_FIELDS

from .conftest import CALLS, counted, notebook_client

TIMEPTS, V = systems.setpoint_steps([0.5], hold=1.0)
LOOPS = {'pid': systems.pid_loop(),
         'adaptive': systems.adaptive_loop(monitor=False)}
PID = {'pid': LOOPS['pid']}
KP = [{'kp': kp} for kp in (20.0, 22.0, 24.0, 26.0, 28.0, 30.0)]


@pytest.fixture(scope='module')
def variants():
    return [systems.physical_variant(payload=2), {'kp': 30.0},
            systems.physical_variant(friction=3)]


@pytest.fixture(scope='module')
def pid_records(variants):
    return sweep(PID, variants, TIMEPTS, V, progress=False)


def test_one_record_per_loop_and_variant_in_order(variants):
    records = sweep(LOOPS, variants[:2], TIMEPTS, V, progress=False)
    assert [(r['loop'], r['index'], r['params']) for r in records] == [
        ('pid', 0, dict(variants[0])), ('pid', 1, variants[1]),
        ('adaptive', 0, dict(variants[0])), ('adaptive', 1, variants[1])]
    assert records[0]['label'] == 'payload x2'
    assert records[0]['factors'] == {'payload': 2}
    assert records[1]['label'] is None and records[1]['factors'] == {}
    for record in records:
        assert tuple(record) == RECORD_FIELDS and record['study'] is None


def test_records_equal_separate_runs(pid_records, variants):
    resp = systems.simulate(LOOPS['pid'], TIMEPTS, V, params=variants[0])
    assert pid_records[0]['metrics'] == systems.metrics(resp)


def test_a_diverging_variant_is_a_result_and_the_others_run():
    records = sweep(PID, [{}, {'pid_kp': 1e4}, {'kp': 30.0}], TIMEPTS, V,
                    progress=False)
    assert [r['ok'] for r in records] == [True, False, True]
    assert records[1]['metrics'] is None
    assert records[1]['error'].startswith('DivergenceError: ')


def _fragile_output(t, x, u, params):
    if params['fragile'] > 0 and t > 0.5:
        raise ArithmeticError('the controller gave up')
    return [5.0 * (u[0] - u[1])]


def test_an_error_that_is_no_simulation_result_stops_the_sweep():
    fragile = ct.nlsys(None, _fragile_output, inputs=['yr', 'theta'],
                       outputs=['i_ref'], params={'fragile': 0.0},
                       name='fragile')
    with pytest.raises(ArithmeticError, match="gave up") as info:
        sweep({'fragile': systems.closed_loop(fragile)},
              [{}, {'fragile': 1.0}, {'kp': 30.0}], TIMEPTS, V,
              progress=False, batch_size=1)
    error, stopped = info.value, info.value.stopped_sweep  # itself
    assert type(error) is ArithmeticError
    assert any("loop 'fragile', variant 1" in note
               for note in error.__notes__)
    assert (stopped.loop, stopped.index) == ('fragile', 1)
    assert [r['index'] for r in stopped.records] == [0]   # nothing for 1
    assert (stopped.finished, stopped.total) == (1, 3)


def test_unknown_names_are_refused_before_any_run():
    with pytest.raises(UnknownNameError, match="'M0'") as info:
        sweep(LOOPS, [{'kp': 30.0}, {'M0': 1.0}], TIMEPTS, V,
              progress=False, measure=counted)
    assert 'variant 1' in str(info.value)
    assert CALLS == []


def test_invalid_values_are_refused_before_any_run():
    with pytest.raises(ValueError, match="variant 1 .*'kp'"):
        sweep(LOOPS, [{}, {'kp': 0.0}], TIMEPTS, V, progress=False,
              measure=counted)
    assert CALLS == []


@pytest.mark.parametrize('call, error, match', [
    (dict(solve_ivp_methd='RK45'), TypeError,
     "'solve_ivp_methd' .*'solve_ivp_method'"),
    (dict(v=np.zeros(5)), ValueError, 'v must be'),
    (dict(timepts=[0.0, 1.0, 0.5]), ValueError, 'timepts'),
    (dict(estimates={'b0': np.nan}), ValueError, 'b0'),
    (dict(estimates={'q': 1.0}), UnknownNameError, "'q'"),
    (dict(loops={'pid': 'pid_loop'}), TypeError, "loop 'pid'"),
    (dict(loops=LOOPS['pid']), TypeError, 'loops must be a dict'),
    (dict(batch_size=0), ValueError, 'batch_size'),
    (dict(initial_state={'arm_q': 1.0}), UnknownNameError, 'arm_q'),
    (dict(measure='iae'), TypeError, 'measure'),
    (dict(executor='pool'), TypeError, 'executor')])
def test_mistakes_are_refused_before_any_run(call, error, match):
    arguments = {'loops': LOOPS, 'timepts': TIMEPTS, 'v': V,
                 'measure': counted, **call}
    with pytest.raises(error, match=match):
        sweep(arguments.pop('loops'), KP[:2], arguments.pop('timepts'),
              arguments.pop('v'), progress=False, **arguments)
    assert CALLS == []


def test_estimates_reach_only_the_loops_with_an_adaptive_law():
    def measure(resp):
        labels = resp.output_labels
        return {'b0_hat0': float(resp.outputs['b0_hat'][0])
                if 'b0_hat' in labels else None}

    records = sweep(LOOPS, [{}], TIMEPTS, V, estimates={'b0': 7.0},
                    progress=False, measure=measure)
    assert [r['ok'] for r in records] == [True, True]
    assert records[1]['metrics']['b0_hat0'] == 7.0


def test_a_failing_measure_is_named_and_its_run_not_stored(tmp_path):
    def fussy(resp):
        if float(resp.outputs['theta'][-1]) > 0 and len(CALLS) == 2:
            raise ZeroDivisionError('my bug')
        CALLS.append(1)
        return {}

    path = tmp_path / 'study.db'
    with pytest.raises(ZeroDivisionError, match='my bug') as info:
        sweep(PID, KP[:4], TIMEPTS, V, progress=False, measure=fussy,
              store=path, batch_size=1)
    error, stopped = info.value, info.value.stopped_sweep  # itself
    assert (stopped.loop, stopped.index) == ('pid', 2)
    assert any('fussy raised it' in note and 'variant 2' in note
               for note in error.__notes__)
    assert [r['index'] for r in load_records(path)] == [0, 1]
    assert stopped.finished == 2


def test_an_unstorable_measure_value_is_named_after_the_first_run(tmp_path):
    def opaque(resp):
        CALLS.append(1)
        return {'response': resp}

    with pytest.raises(MeasureError, match=r'opaque returned a value .*'
                       r"\['response'\] is a TimeResponseData") as info:
        sweep(PID, KP, TIMEPTS, V, progress=False, measure=opaque)
    assert CALLS == [1]                       # found after one run
    assert isinstance(info.value.value['response'], ct.TimeResponseData)


def test_numpy_values_are_stored_as_plain_numbers_and_lists():
    def arrays(resp):
        return {'theta': np.asarray(resp.outputs['theta'][:3]),
                'n': np.int64(3), 'peak': np.float64(1.5)}

    record = sweep(PID, KP[:1], TIMEPTS, V, progress=False,
                   measure=arrays)[0]
    assert isinstance(record['metrics']['theta'], list)
    assert type(record['metrics']['n']) is int


def test_an_interrupted_sweep_keeps_what_finished_and_says_so(tmp_path):
    def interrupted(resp):
        CALLS.append(1)
        if len(CALLS) == 3:
            raise KeyboardInterrupt          # as Ctrl-C would, mid-sweep
        return {}

    path = tmp_path / 'study.db'
    with pytest.raises(KeyboardInterrupt) as info:
        sweep(PID, KP, TIMEPTS, V, progress=False, measure=interrupted,
              store=path, batch_size=1)
    assert '2 of 6 runs finished' in ''.join(info.value.__notes__)
    assert len(load_records(path)) == 2


def test_progress_bar_counts_runs_and_failures(capsys):
    sweep(PID, [{}, {'pid_kp': 1e4}], TIMEPTS, V, progress=True)
    err = capsys.readouterr().err
    assert 'sweep' in err and '2/2' in err and 'failed=1' in err


def test_the_notebook_bar_needs_ipywidgets_and_never_warns(tmp_path):
    """In a notebook: tqdm's widget with ipywidgets, text without it (not
    tqdm's "IProgress not found" warning)."""
    code = ("import systems\nT, V = systems.setpoint_steps([0.5], 0.2)\n"
            "loops = {'pid': systems.pid_loop()}\n"
            "systems.sweep(loops, [{}], T, V, progress=True);")
    hide = "import sys\nsys.modules['ipywidgets'] = None\n"
    notebook = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell(code), nbformat.v4.new_code_cell(
            hide + code.replace('[{}]', "[{'kp': 30.0}]"))])
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    notebook_client(notebook, root, timeout=120).execute()
    widget, text = ([output for output in cell.outputs]
                    for cell in notebook.cells)
    assert any('application/vnd.jupyter.widget-view+json'
               in output.get('data', {}) for output in widget)
    shown = ''.join(output.get('text', '') for output in text)
    assert 'sweep' in shown and 'IProgress' not in shown


def _killing_measure(resp):
    """Kills the pool worker (never the sweeping process) on kp = 26."""
    if multiprocessing.parent_process() is not None and \
            resp.params.get('kp') == 26.0:
        os.kill(os.getpid(), signal.SIGKILL)
    CALLS.append(1)
    return {'final_theta': float(resp.outputs['theta'][-1])}


def test_an_executor_gives_the_same_records(pid_records, variants):
    with ProcessPoolExecutor(max_workers=2) as executor:
        pooled = sweep(PID, variants, TIMEPTS, V, executor=executor,
                       progress=False, batch_size=1)
    apart = sweep(PID, variants, TIMEPTS, V, progress=False, batch_size=1)
    assert pooled == apart
    assert pooled[0]['label'] == 'payload x2'


def test_a_killed_pool_worker_keeps_every_finished_run(tmp_path):
    path = tmp_path / 'study.db'
    with pytest.raises(IncompleteSweepError, match='BrokenProcessPool') as \
            info, ProcessPoolExecutor(max_workers=1) as executor:
        sweep(PID, KP, TIMEPTS, V, progress=False, executor=executor,
              measure=_killing_measure, store=path, batch_size=1)
    error = info.value
    assert 'calling sweep again with the same arguments resumes' in \
        str(error)
    stored = load_records(path)
    assert error.finished == len(stored) >= 1     # the probe at least
    assert {r['index'] for r in stored} <= {0, 1, 2}  # before kp = 26
    CALLS.clear()
    records = sweep(PID, KP, TIMEPTS, V, progress=False,
                    measure=_killing_measure, store=path)
    assert len(CALLS) == len(KP) - error.finished  # only what was missing
    assert [r['params'] for r in records] == KP and all(
        r['ok'] for r in records)


class _FailingSubmit(cf.Executor):
    """A thread pool whose submit fails at its `fail_at`-th task."""

    def __init__(self, fail_at):
        self.inner, self.fail_at, self.submitted = \
            cf.ThreadPoolExecutor(2), fail_at, 0

    def submit(self, fn, /, *args, **kwargs):
        self.submitted += 1
        if self.submitted == self.fail_at:
            raise RuntimeError('the cluster went away')
        return self.inner.submit(fn, *args, **kwargs)

    def shutdown(self, wait=True, **kwargs):
        self.inner.shutdown(wait)


def test_a_failing_submit_keeps_the_finished_runs(tmp_path):
    path = tmp_path / 'study.db'
    executor = _FailingSubmit(fail_at=4)
    with pytest.raises(IncompleteSweepError, match='went away') as info:
        sweep(PID, KP, TIMEPTS, V, progress=False, executor=executor,
              measure=counted, store=path, batch_size=1)
    executor.shutdown()
    # The first run ran here, the next three in the pool: all four kept.
    assert info.value.finished == len(load_records(path)) == 4
    CALLS.clear()
    sweep(PID, KP, TIMEPTS, V, progress=False, measure=counted,
          store=path)
    assert len(CALLS) == 2


class _Counting(cf.ThreadPoolExecutor):
    def __init__(self):
        super().__init__(max_workers=2)
        self.tasks = []

    def submit(self, fn, /, *args, **kwargs):
        self.tasks.append(len(args[0].task.variants))
        return super().submit(fn, *args, **kwargs)


def test_tasks_carry_several_runs_with_an_executor(monkeypatch):
    """About one task per worker, not one per run (the pool measured
    slower than serial with single-run tasks)."""
    monkeypatch.setitem(systems.sweeps.dispatch.LEAST_RUNS, 'compiled', 5)
    monkeypatch.setitem(systems.sweeps.dispatch.LEAST_RUNS, 'numpy', 5)
    with _Counting() as executor:
        records = sweep(PID, KP * 3, TIMEPTS, V, progress=False,
                        executor=executor)
    assert len(records) == 18 and all(r['ok'] for r in records)
    assert executor.tasks == [9, 8]       # after one run here


def test_runs_too_short_to_pay_for_an_executor_run_here():
    with _Counting() as executor:
        records = sweep(PID, KP, TIMEPTS, V, progress=False,
                        executor=executor)
    assert executor.tasks == []           # 6 runs of milliseconds each
    assert records == sweep(PID, KP, TIMEPTS, V, progress=False)


def test_tasks_are_counted_not_timed(monkeypatch):
    """The same sweep forms the same tasks however slow the runs are."""
    def slow_metrics(resp):
        time.sleep(0.005)
        return systems.metrics(resp)

    sizes = []
    for measure in (systems.metrics, slow_metrics):
        with _Counting() as executor:
            sweep(PID, KP * 30, TIMEPTS, V, progress=False,
                  executor=executor, measure=measure)
        sizes.append(executor.tasks)
    assert sizes[0] == sizes[1] and sum(sizes[0]) == len(KP) * 30 - 1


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
    assert back.factors == variant.factors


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


@pytest.mark.parametrize('bounds', [(3, 1), (0, np.inf), (-1, 2),
                                    (np.nan, 1), (0, 'x'), (1,)])
def test_random_variants_refuse_a_range_they_cannot_draw_from(bounds):
    with pytest.raises((ValueError, TypeError), match="'payload'"):
        systems.random_variants(2, payload=bounds)
