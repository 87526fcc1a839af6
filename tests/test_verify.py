"""systems.verify: the requirements as a sweep's measure, and its report."""

import math

import numpy as np
import pytest

import blocks
import systems
from systems.errors import UnknownNameError
from systems.requirements import overshoot, peak, tracks
from systems.requirements.verification import RESOLUTION, refine

T, V = systems.setpoint_steps([1.0, 0.0], 1.5)          # 5 ms samples
GRID = systems.physical_grid(payload=[0, 1, 3], friction=[1, 5])


def spike_output(t, yr, theta, K, A, tc, w):
    """A P controller whose command has a hat of height A, 2w wide at tc.
    """
    hat = np.maximum(0.0, 1.0 - np.abs(t - tc) / w)
    return (K * (yr - theta) + A * hat,)


def spiking_loop():
    """A loop with a 1 ms spike of i_ref centred between two 5 ms samples.
    """
    controller = blocks.Block(
        blocks.Kernel(params=('K', 'A', 'tc', 'w'), output=spike_output),
        inputs=['yr', 'theta'], outputs=['i_ref'],
        params={'K': 8.0, 'A': 30.0, 'tc': 1.0025, 'w': 0.5e-3},
        name='spiky')
    return systems.closed_loop(controller)


def test_refine_keeps_the_points_and_the_input():
    fine, v = refine(T, V, 0.4e-3)
    assert set(T) <= set(fine) and np.max(np.diff(fine)) <= 0.4e-3 + 1e-15
    # Steps stay steps (the same jumps), read on the fine grid ...
    assert np.array_equal(v.times, V.times) and np.array_equal(
        v.levels, V.levels)
    assert np.array_equal(np.asarray(v), V.at(fine))
    # ... samples are interpolated, as simulate interpolates them.
    fine, v = refine(T, np.asarray(V), 0.4e-3)
    assert np.allclose(v, np.interp(fine, T, V), rtol=0, atol=0)
    assert refine(T, V, None)[0] is not None
    assert np.array_equal(refine(T, V, None)[0], T)
    with pytest.raises(ValueError, match='resolution'):
        refine(T, V, 0.0)


def test_a_1ms_spike_between_the_5ms_samples_is_seen():
    loop = spiking_loop()
    requirement = peak('i_ref', 20.0)
    # On the 5 ms samples the spike passes unseen ...
    coarse = requirement.margin(systems.simulate(loop, T, V))
    assert coarse > 0
    # ... as verify sees it, it is seen: the hat's top, 30 A on top of
    # the P command, violates the 20 A limit.  (The hat is the block's
    # own pulse in time, which no state feels: its kernel reads its time,
    # so verify reports the run on its 0.5 ms grid, besides the solver's
    # steps where it reports them; tests/test_extremes.py.)
    report = systems.verify({'spiky': loop}, [{}], T, V,
                            {'spike': requirement})
    assert RESOLUTION == 0.5e-3 and report.resolution == RESOLUTION
    margin = report.check('spiky', 0, 'spike').margin
    assert margin < -5 and not report.passed


@pytest.fixture(scope='module')
def report():
    loops = {'adaptive': systems.adaptive_loop(monitor=False),
             'pid': systems.pid_loop()}
    requirements = {'current': peak('i', 10.0), 'voltage': peak('u', 24.0),
                    'tracking': tracks(0.1, after=1.0),
                    'overshoot': overshoot(5.0)}
    # batch_size=1: each variant alone, as `simulate` runs it, so that the
    # margins equal separate runs exactly on every path (numpy-path
    # batches agree with them to the solver's tolerance only).
    return systems.verify(loops, GRID, T, V, requirements, batch_size=1)


def test_the_report_holds_each_margin_as_the_requirement_gives_it(report):
    # As verify simulates it: resolved at its solver's steps (CVODE), or
    # on the grid refined to the resolution (the other routes).
    resp = systems.simulate(systems.pid_loop(), T, V, params=dict(GRID[5]),
                            resolve_extremes=RESOLUTION)
    for name, requirement in report.requirements:
        assert report.check('pid', GRID[5].label, name).margin == \
            requirement.margin(resp)
    assert report.margins.shape == (2, len(GRID), 4)


def test_pass_fail_per_check_loop_and_requirement(report):
    checks = report.checks()
    assert len(checks) == report.margins.size
    assert report.passed == all(c.passed for c in checks)
    assert report.failures() == [c for c in checks if c.margin < 0]
    passes = report.passes()
    for (loop, name), ok in passes.items():
        assert ok == all(c.passed for c in checks
                         if c.loop == loop and c.requirement == name)
    # With three times the payload the adaptive loop, starting from the
    # nominal model's estimates, lags the reference by more than 0.1 rad
    # a second after the 1.5 s moves; the PID keeps within it.
    assert not report.check('adaptive', 'payload x3', 'tracking').passed
    assert passes[('pid', 'tracking')] and not report.passed


def test_the_worst_variant_has_the_least_margin(report):
    for worst in report.worst():
        k = report.loops.index(worst.loop)
        r = report.names.index(worst.requirement)
        assert worst.margin == report.margins[k, :, r].min()
        assert worst.variant == report.labels[worst.index]
    one = report.worst('adaptive', 'tracking')
    assert one.variant.startswith('payload x3')


def test_table_summary_and_figure(report):
    table = report.to_dataframe()
    assert list(table.columns) == ['loop', 'variant', 'friction', 'payload',
                                   'current', 'voltage', 'tracking',
                                   'overshoot', 'error']
    assert len(table) == 2 * len(GRID)
    assert np.array_equal(table[report.names].to_numpy(),
                          report.margins.reshape(-1, 4))
    summary = report.summary()
    passed = int(np.sum(report.margins >= 0))
    assert summary.startswith(f'**{passed} of {report.margins.size} checks')
    assert '| adaptive | tracking |' in summary and 'FAILS' in summary
    fig = report.figure('tracking')
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in panels] == ['adaptive', 'pid']
    # The adaptive loop's tracking margin changes sign over the payload:
    # the boundary is drawn there, not on the PID's panel (all met).
    assert panels[0].collections and not panels[1].collections


def test_a_diverged_run_has_margin_minus_infinity_and_keeps_its_error():
    loop = systems.adaptive_loop(monitor=False)
    report = systems.verify({'adaptive': loop}, [{}, {'sign_b0': -1}], T, V,
                            [peak('i', 10.0)], resolution=None)
    good, bad = (report.check('adaptive', j, 'peak |i| <= 10 A')
                 for j in (0, 1))
    assert good.passed and good.error is None
    assert bad.margin == -math.inf and not bad.passed
    assert bad.error.startswith('DivergenceError')
    assert 'DivergenceError' in str(bad)


def test_a_requirement_on_a_missing_signal_is_refused_before_any_run():
    ideal = systems.adaptive_loop(True, monitor=False)      # no motor: no u
    with pytest.raises(UnknownNameError, match="'u'"):
        systems.verify({'ideal': ideal}, GRID, T, V, [peak('u', 24.0)])
    with pytest.raises(ValueError, match='named twice'):
        systems.verify({'ideal': ideal}, GRID, T, V,
                       [peak('i_ref', 1.0), peak('i_ref', 1.0)])
    with pytest.raises(TypeError, match='Requirement'):
        systems.verify({'ideal': ideal}, GRID, T, V, {'x': 'peak'})


def test_a_store_keeps_the_margins_and_resumes(tmp_path, monkeypatch):
    monkeypatch.setenv('INTERLACED_CACHE', str(tmp_path / 'cache'))
    store = tmp_path / 'verify.db'
    loops = {'pid': systems.pid_loop()}
    first = systems.verify(loops, GRID, T, V, [peak('i', 10.0)], store=store,
                           study='mine')
    again = systems.verify(loops, GRID, T, V, [peak('i', 10.0)], store=store,
                           study='mine')
    assert np.array_equal(first.margins, again.margins)
    records = systems.load_records(store, study='mine')
    assert [r['metrics'] for r in records] == \
        [r['metrics'] for r in first.records]
    # A different limit is a different measure: computed anew.
    other = systems.verify(loops, GRID, T, V, [peak('i', 5.0)], store=store)
    assert np.allclose(other.margins, first.margins - 5.0)


# -- the three-line suite of docs/own_controller.md: one's own controller --

def p_output(t, yr, theta, K):
    return (K * (yr - theta),)


MY_LOOP = systems.closed_loop(blocks.Block(
    blocks.Kernel(params=('K',), output=p_output), inputs=['yr', 'theta'],
    outputs=['i_ref'], params={'K': 8.0}, name='p_controller'))
MY_REQUIREMENTS = {'current <= 10 A': peak('i', 10.0),
                   'voltage <= 24 V': peak('u', 24.0)}


def test_my_controller_over_the_grid():
    report = systems.verify({'mine': MY_LOOP}, GRID, T, V, MY_REQUIREMENTS)
    assert report.passed, report.summary()


@pytest.fixture(scope='module')
def my_report():
    return systems.verify({'mine': MY_LOOP}, GRID, T, V, MY_REQUIREMENTS)


@pytest.mark.parametrize('variant', [v.label for v in GRID])
@pytest.mark.parametrize('requirement', MY_REQUIREMENTS)
def test_my_controller_case_by_case(my_report, variant, requirement):
    check = my_report.check('mine', variant, requirement)
    assert check.passed, check


@pytest.mark.many_runs      # 4 loops x 21 variants
def test_python_m_systems_verify_prints_the_report(capsys):
    from systems.studies.drive_check import main
    report = main(['--resolution', '0'])           # on the 5 ms samples
    out = capsys.readouterr().out
    assert out.startswith('**') and '| PID | voltage <= 24 V |' in out
    assert 'margins on the given time points' in out
    assert len(report.loops) == 4 and len(report.variants) == 21
    with pytest.raises(SystemExit):
        main(['--resolution', '-1'])
