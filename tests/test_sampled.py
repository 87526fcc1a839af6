"""Digital control: sampled blocks in continuous loops, on every route.

Oracles: a sampled linear loop equals, at its samples, the discrete closed
loop python-control computes (``ct.c2d`` of the plant, zero-order hold);
the digital PID loop equals a segment-by-segment ``solve_ivp`` reference
written here, plant and controller by hand; the digital adaptive loop
approaches the continuous one at the first order forward Euler promises.
"""

import math

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import blocks
import systems
from systems.simulation import compiled, routes

TIGHT = {'rtol': 1e-11, 'atol': 1e-13}

#: Every route a kernel loop runs on here (the compiled ones where they
#: are available), as `simulate`'s keywords.
ROUTES = {
    'CVODE': pytest.param({'solve_ivp_method': 'CVODE'}, marks=pytest.mark
                          .skipif(routes.named('CVODE').missing() is not None,
                                  reason='CVODE is unavailable here')),
    'odeint': pytest.param({'solve_ivp_method': 'odeint'}, marks=pytest.mark
                           .skipif(compiled.unavailable() is not None,
                                   reason='the compiled path is unavailable')),
    'numpy': pytest.param({'path': 'numpy'}),
}


def pid_controller_tf():
    """A PID with a filtered derivative, as a transfer function (e ->
    i_ref)."""
    s = ct.tf('s')
    return ct.tf(10 + 30 / s + 1.5 * s / (0.002 * s + 1), inputs='e',
                 outputs='i_ref')


# -- building digital loops --------------------------------------------------

@pytest.mark.parametrize('method', ['zoh', 'tustin'])
def test_a_c2d_controller_joins_a_continuous_loop(method):
    digital = ct.c2d(pid_controller_tf(), 0.001, method=method)
    loop = systems.closed_loop([ct.summing_junction(
        inputs=['yr', '-theta'], output='e'), ct.tf(
            digital, inputs='e', outputs='i_ref')])
    (sampled,) = [b for b in loop.syslist if blocks.is_sampled(b)]
    assert blocks.declaration(sampled).sampling.period == 0.001
    assert isinstance(loop, ct.InterconnectedSystem) and ct.isctime(loop)
    t, v = systems.setpoint_steps([1.0], 2.0)
    resp = systems.simulate(loop, t, v, path='numpy')
    assert abs(resp.outputs['theta'][-1] - 1.0) < 0.01
    if compiled.unavailable() is None:
        fast = systems.simulate(loop, t, v)
        assert np.max(np.abs(fast.outputs['theta']
                             - resp.outputs['theta'])) < 1e-6


def test_python_control_itself_refuses_a_sampled_loop():
    """Its input_output_response would hold the discrete states still:
    the sampled block refuses, naming itself and the way out."""
    loop = systems.pid_loop(digital=0.001)
    t, v = systems.setpoint_steps([1.0], 0.1)
    with pytest.raises(blocks.SampledBlockError,
                       match="is sampled every 0.001 s.*systems.simulate"):
        ct.input_output_response(loop, t, np.asarray(v))
    with pytest.raises(ValueError, match="python-control cannot stop at "
                                         "the samples of 'reference', 'pid'"):
        systems.simulate(loop, t, v, path='python-control')


def test_a_discrete_nlsys_runs_on_the_numpy_path_only():
    """A digital PI as python-control's discrete functions, and as its
    matrices: the same loop, to the solver's tolerance."""
    as_functions = ct.nlsys(lambda t, x, u, p: [x[0] + 0.001 * u[0]],
                            lambda t, x, u, p: [10.0 * u[0] + 30.0 * x[0]],
                            inputs=['e'], outputs=['i_ref'], states=1,
                            dt=0.001, name='pi_d')
    as_matrices = ct.ss(1.0, 0.001, 30.0, 10.0, dt=0.001, inputs=['e'],
                        outputs=['i_ref'], name='pi_d')
    error = ct.summing_junction(inputs=['yr', '-theta'], output='e')
    loop = systems.closed_loop([error, as_functions])
    t, v = systems.setpoint_steps([0.5], 1.0)
    resp = systems.simulate(loop, t, v, solve_ivp_kwargs=TIGHT)
    same = systems.simulate(systems.closed_loop([error, as_matrices]), t, v,
                            path='numpy', solve_ivp_kwargs=TIGHT)
    np.testing.assert_allclose(resp.outputs['theta'], same.outputs['theta'],
                               atol=1e-9)
    why = ("'pi_d' is sampled with python-control's functions"
           if compiled.unavailable() is None else
           "the compiled path does not apply to 'closed_loop' here")
    with pytest.raises(ValueError, match=why):
        systems.simulate(loop, t, v, path='compiled')


def _counter_next(t, count, e, gain):
    return (count + gain * e,)


def _counter_output(t, count, e, gain):
    return (count,)


def test_a_block_with_a_discrete_kernel_runs_on_every_route():
    """blocks.Block with a period: its kernel's update is the next state."""
    counter = blocks.Block(
        blocks.Kernel(params=('gain',), update=_counter_next,
                      output=_counter_output, feedthrough=True),
        inputs=['e'], outputs=['i_ref'], states=['count'],
        params={'gain': 2.0}, name='counter', period=0.01)
    loop = systems.closed_loop([ct.summing_junction(
        inputs=['yr', '-theta'], output='e'), counter])
    t, v = systems.setpoint_steps([0.5], 0.5)
    answers = [systems.simulate(loop, t, v, path='numpy',
                                solve_ivp_kwargs=TIGHT)]
    if compiled.unavailable() is None:
        answers.append(systems.simulate(loop, t, v, solve_ivp_kwargs=TIGHT))
    for resp in answers:
        # The count adds gain*e once a sample: 51 samples in [0, 0.5].
        count = resp.states[loop.state_labels.index('counter_count')]
        assert count[-1] != 0
        np.testing.assert_allclose(count, answers[0].states[
            loop.state_labels.index('counter_count')], rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize('period, error, match', [
    (0.0, ValueError, 'positive and finite'),
    (-0.001, ValueError, 'positive and finite'),
    (math.inf, ValueError, 'positive and finite'),
    (math.nan, ValueError, 'positive and finite'),
    (True, TypeError, 'dt=True'),
    ('1 ms', TypeError, 'positive number of seconds'),
])
def test_a_period_that_is_no_period_is_refused(period, error, match):
    with pytest.raises(error, match=match):
        systems.pid_loop(digital=blocks.Digital(period))
    with pytest.raises(error, match=match):
        blocks.sampled(blocks.pid_position_controller(**systems.pid_gains()),
                       period)


def test_other_bad_sampling_is_refused_naming_the_block():
    pid = blocks.pid_position_controller(**systems.pid_gains())
    with pytest.raises(ValueError, match=r"block 'pid'.*phase.*\[0, 0.001\)"):
        blocks.sampled(pid, 0.001, phase=0.001)
    with pytest.raises(TypeError, match="block 'pid': delay must be"):
        blocks.sampled(pid, 0.001, delay='yes')
    with pytest.raises(ValueError, match="method must be one of"):
        blocks.sampled(pid, 0.001, method='rk4')
    with pytest.raises(ValueError, match="'pid' is not linear"):
        blocks.sampled(pid, 0.001, method='zoh')
    with pytest.raises(ValueError, match="sampled already"):
        blocks.sampled(blocks.sampled(pid, 0.001), 0.001)
    with pytest.raises(TypeError, match="continuous: give the sample period"):
        blocks.sampled(pid)
    no_period = ct.nlsys(lambda t, x, u, p: x, None, states=1, inputs=['e'],
                         outputs=['i_ref'], dt=True, name='anytime')
    with pytest.raises(TypeError, match="'anytime' is discrete time without "
                                        "a period"):
        systems.closed_loop(no_period)
    digital = ct.c2d(pid_controller_tf(), 0.001)
    with pytest.raises(ValueError, match="period 0.001 s, not 0.002 s"):
        blocks.sampled(digital, 0.002)


def test_a_sampled_input_that_no_block_produces_is_refused():
    digital = ct.tf(ct.c2d(pid_controller_tf(), 0.001), inputs='err',
                    outputs='i_ref')
    with pytest.raises(systems.SignalError, match="reads 'err'"):
        systems.closed_loop(digital)


def test_a_coarse_output_grid_keeps_every_sample():
    """Outputs at the time points, updates at every sample between them."""
    loop = systems.pid_loop(digital=0.001)
    fine_t, fine_v = systems.setpoint_steps([1.0, 0.5], 0.5, dt=0.001)
    coarse_t, coarse_v = systems.setpoint_steps([1.0, 0.5], 0.5, dt=0.01)
    fine = systems.simulate(loop, fine_t, fine_v, path='numpy',
                            solve_ivp_kwargs=TIGHT)
    coarse = systems.simulate(loop, coarse_t, coarse_v, path='numpy',
                              solve_ivp_kwargs=TIGHT)
    np.testing.assert_allclose(coarse.outputs['theta'],
                               fine.outputs['theta'][::10], atol=1e-9)


# -- oracle 1: a linear loop against python-control's discrete closed loop ---

A1, A2, B0 = (systems.NOMINAL_PLANT[k] for k in ('a1', 'a2', 'b0'))
PERIOD = 0.001


def _linear_plant():
    """The arm linearized at rest at 0 rad, driven by an ideal current."""
    return ct.ss([[0, 1], [-A2, -A1]], [[0], [B0]], [[1, 0]], [[0]],
                 inputs='i_ref', outputs='theta', name='linear_arm')


def _linear_arm_update(t, theta, omega, i_ref, a1, a2, b0):
    return omega, b0 * i_ref - a1 * omega - a2 * theta


def _linear_arm_output(t, theta, omega, a1, a2, b0):
    return (theta,)


def _linear_arm_block():
    """`_linear_plant` as a block with a kernel (the compiled path's)."""
    return blocks.Block(
        blocks.Kernel(params=('a1', 'a2', 'b0'), update=_linear_arm_update,
                      output=_linear_arm_output, feedthrough=False),
        inputs=['i_ref'], outputs=['theta'], states=['theta', 'omega'],
        params={'a1': A1, 'a2': A2, 'b0': B0}, name='linear_arm')


@pytest.mark.parametrize('route', ROUTES.values(), ids=ROUTES)
def test_a_sampled_linear_loop_is_pythoncontrols_discrete_closed_loop(route):
    controller = ct.c2d(ct.ss(pid_controller_tf()), PERIOD, method='zoh')
    error = ct.summing_junction(inputs=['v', '-theta'], output='e',
                                name='error')
    loop = ct.interconnect([_linear_arm_block(), error,
                            blocks.sampled(controller, name='pd')],
                           inputs='v', outputs=['theta', 'i_ref'])
    n = 600
    timepts = np.arange(n + 1) * PERIOD
    resp = systems.simulate(loop, timepts, 1.0, solve_ivp_kwargs={
        'rtol': 1e-12, 'atol': 1e-14}, **route)
    # python-control's own: the plant discretized with a zero-order hold,
    # the same controller, one discrete loop.
    plant = ct.c2d(_linear_plant(), PERIOD, method='zoh')
    discrete = ct.interconnect(
        [plant, ct.summing_junction(inputs=['v', '-theta'], output='e',
                                    dt=PERIOD),
         ct.ss(controller, inputs='e', outputs='i_ref')],
        inputs='v', outputs=['theta', 'i_ref'])
    reference = ct.input_output_response(discrete, timepts, 1.0)
    np.testing.assert_allclose(resp.outputs['theta'],
                               reference.outputs['theta'], rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(resp.outputs['i_ref'],
                               reference.outputs['i_ref'], rtol=0,
                               atol=1e-8)


# -- oracle 2: the digital PID loop against a reference written by hand ------

def _hand_written_digital_pid(timepts, levels, hold, period):
    """The digital PID loop, integrated piece by piece with solve_ivp.

    At each sample the reference model's and the PID's outputs (Euler:
    their own equations stepped once a sample), held until the next;
    between samples the arm, the motor and the PI current loop.
    """
    p, g, c = systems.NOMINAL_PLANT, systems.NOMINAL_GAINS, \
        systems.pid_gains()
    lam1, lam2, kp, Ti = g['lam1'], g['lam2'], g['kp'], g['Ti']

    def plant(t, x, i_ref):
        theta, omega, i, v03 = x
        u = kp * (i_ref - i) + v03
        return [omega, p['b0'] * i - p['a1'] * omega
                - p['a2'] * np.sin(theta),
                -p['a3'] * omega - p['a4'] * i + p['a5'] * u,
                kp * (i_ref - i) / Ti]

    x = np.zeros(4)
    x1d = x2d = integral = filtered = 0.0
    out, k, samples = [], 0, int(round(timepts[-1] / period))
    for k in range(samples + 1):
        t = k * period
        v = levels[min(int(t / hold + 1e-9), len(levels) - 1)]
        yr = x1d
        i_ref = (c['pid_kp'] * (yr - x[0]) + c['pid_ki'] * integral
                 - c['pid_kd'] * (x[0] - filtered) / c['pid_tf'])
        x1d, x2d = (x1d + period * x2d,
                    x2d + period * (lam1 * (v - x1d) - lam2 * x2d))
        integral, filtered = (integral + period * (yr - x[0]),
                              filtered + period * (x[0] - filtered)
                              / c['pid_tf'])
        out.append((t, x[0]))
        if k == samples:
            break
        piece = solve_ivp(plant, (t, t + period), x, method='Radau',
                          args=(i_ref,), rtol=1e-12, atol=1e-14)
        x = piece.y[:, -1]
    times, theta = np.array(out).T
    return np.interp(timepts, times, theta), theta


@pytest.fixture(scope='module')
def hand_written_pid():
    """The scenario, and the hand-written digital PID's angle at each
    sample (half a minute of solve_ivp: computed once a worker)."""
    levels, hold = [1.0, 0.5], 0.3
    timepts, v = systems.setpoint_steps(levels, hold, dt=PERIOD)
    _, theta = _hand_written_digital_pid(timepts, levels, hold, PERIOD)
    return timepts, v, theta


# Slow (the reference half a minute, the run on the numpy path as much):
# CI's first pass runs it on every route named, in one worker (one
# reference); the later passes would run the same cases again, or skip.
@pytest.mark.slow
@pytest.mark.xdist_group('hand-written digital PID')
@pytest.mark.parametrize('route', ROUTES.values(), ids=ROUTES)
def test_the_digital_pid_loop_is_the_hand_written_reference(
        route, hand_written_pid):
    timepts, v, theta = hand_written_pid
    resp = systems.simulate(systems.pid_loop(digital=PERIOD), timepts, v,
                            solve_ivp_kwargs=TIGHT, **route)
    np.testing.assert_allclose(resp.outputs['theta'], theta, rtol=0,
                               atol=1e-8)


def test_two_periods_run_together():
    """The reference model at 2 ms, the PID at 1 ms: every instant of
    either, the union of their samples; the same on every route."""
    gains = systems.NOMINAL_GAINS
    reference = blocks.sampled(blocks.reference_model(gains['lam1'],
                                                      gains['lam2']), 0.002)
    pid = blocks.sampled(blocks.pid_position_controller(
        **systems.pid_gains()), 0.001)
    plant = systems.pid_loop().syslist[2:]          # arm, motor, PI loop
    loop = ct.interconnect([reference, pid, *plant], inputs=['v'],
                           outputs=['theta', 'i_ref', 'yr'], params={})
    t, v = systems.setpoint_steps([1.0], 0.2, dt=0.001)
    numpy_ = systems.simulate(loop, t, v, path='numpy')
    yr = numpy_.outputs['yr']
    # The reference's held output changes at its own samples only.
    assert np.all(yr[1::2] == yr[0:-1:2])
    if compiled.unavailable() is None:
        fast = systems.simulate(loop, t, v)
        np.testing.assert_allclose(fast.outputs['theta'],
                                   numpy_.outputs['theta'], atol=1e-7)


@pytest.mark.parametrize('route', ROUTES.values(), ids=ROUTES)
def test_a_delay_holds_the_command_one_period_longer(route):
    loop = systems.pid_loop(digital=blocks.Digital(0.001, delay=True))
    t, v = systems.setpoint_steps([1.0], 0.05, dt=0.001)
    late = systems.simulate(loop, t, v, **route)
    held, waiting = (late.states[loop.state_labels.index(
        f'computation_delay_i_ref_{s}')] for s in ('held', 'next'))
    computed = late.states[loop.state_labels.index(
        'pid_i_ref_computed_held')]
    # The command computed at a sample is applied at the next one: the
    # delay is on the command only (the reference runs in the sample).
    assert held[0] == 0.0 and np.any(waiting != 0)
    np.testing.assert_array_equal(waiting, computed)
    np.testing.assert_array_equal(held[1:], waiting[:-1])
    np.testing.assert_array_equal(late.outputs['i_ref'], held)


def test_a_delayed_pid_is_the_pid_block_sampled_with_a_delay():
    """The PID's only output is its command: delaying the command is
    delaying the block (``blocks.sampled(pid, delay=True)``)."""
    period = 0.001
    t, v = systems.setpoint_steps([1.0, 0.0], 0.1, dt=0.001)
    built = systems.pid_loop(digital=blocks.Digital(period, delay=True))
    p = dict(systems.pid_gains())
    by_hand = systems.closed_loop(
        blocks.sampled(blocks.pid_position_controller(**p), period,
                       delay=True),
        digital=period, name='by_hand')
    a, b = (systems.simulate(loop, t, v, path='numpy',
                             solve_ivp_kwargs=TIGHT)
            for loop in (built, by_hand))
    np.testing.assert_allclose(a.outputs['theta'], b.outputs['theta'],
                               rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.outputs['i_ref'], b.outputs['i_ref'])


def test_a_delayed_adaptive_law_corrects_its_filters_within_the_sample():
    """Only the command waits a period: the law's filter corrections n1,
    n2 and its estimates reach the filters within the sample, as in a
    program that applies its command at the next tick."""
    loop = systems.adaptive_loop(
        monitor=False, digital=blocks.Digital(0.001, delay=True))
    names = [b.name for b in loop.syslist]
    assert 'computation_delay' in names
    law = loop.syslist[names.index('adaptive_law')]
    assert 'i_ref_computed' in law.output_labels
    assert not [s for s in law.state_labels if s.endswith('_next')]
    delay = loop.syslist[names.index('computation_delay')]
    assert (delay.input_labels, delay.output_labels) == (
        ['i_ref_computed'], ['i_ref'])
    t, v = systems.setpoint_steps([1.0], 0.05, dt=0.001)
    r = systems.simulate(loop, t, v, path='numpy')
    computed = r.states[loop.state_labels.index(
        'adaptive_law_i_ref_computed_held')]
    np.testing.assert_array_equal(r.outputs['i_ref'][1:], computed[:-1])


# -- the digital adaptive loop approaches the continuous one -----------------

def test_the_digital_adaptive_loop_approaches_the_continuous_one():
    """Forward Euler once a sample and a zero-order hold: the distance to
    the continuous loop falls as the period, halved with it (order 1)."""
    t, v = systems.setpoint_steps([1.0], 1.0, dt=0.004)
    estimates = systems.NOMINAL_ESTIMATES
    continuous = systems.simulate(systems.adaptive_loop(monitor=False), t,
                                  v, estimates=estimates)
    distances = []
    for period in (0.004, 0.002, 0.001, 0.0005):
        digital = systems.simulate(systems.adaptive_loop(
            monitor=False, digital=period), t, v, estimates=estimates)
        distances.append(np.max(np.abs(digital.outputs['theta']
                                       - continuous.outputs['theta'])))
    orders = np.log2(np.array(distances[:-1]) / np.array(distances[1:]))
    print('distances', distances, 'orders', orders)
    assert np.all((0.8 < orders) & (orders < 1.25)), (distances, orders)


# -- steps: exact jumps, whatever the spacing ---------------------------------

@pytest.mark.parametrize('route', [*ROUTES.values(),
                                   pytest.param({'path': 'python-control'})],
                         ids=[*ROUTES, 'python-control'])
def test_a_step_margin_does_not_depend_on_the_spacing(route):
    """The issue's table: the nominal adaptive loop against peak('u', 24)
    gave +4.67, -0.74, -32.3 and -43.6 V at 10, 5, 1 and 0.5 ms as ramps;
    as steps it is one margin (the value at a jump is the value just
    after it, the spike's top)."""
    from systems.requirements import peak
    from systems.studies.variation import REPEATED_HOLD, REPEATED_MOVES
    loop = systems.adaptive_loop(monitor=False)
    margins = []
    spacings = (0.01, 0.005, 0.001, 0.0005)
    if route.get('path') in ('numpy', 'python-control'):
        spacings = (0.01, 0.005)          # minutes on these paths
    for dt in spacings:
        t, v = systems.setpoint_steps(REPEATED_MOVES[:3], REPEATED_HOLD,
                                      dt=dt)
        resp = systems.simulate(loop, t, v, estimates=systems
                                .NOMINAL_ESTIMATES, **route)
        margins.append(peak('u', 24.0).margin(resp))
    print(dict(zip(spacings, margins, strict=True)))
    assert np.ptp(margins) < 1e-4, margins


def test_a_verdict_sees_a_delayed_spike_whatever_the_spacing():
    """A delayed command jumps at a sample instant, not at the set-point's
    jump: verify's grid holds every sample instant, so the verdict is the
    one of a 10 us grid at 10, 5 and 1 ms spacing.  (On the 0.5 ms grid
    alone the spike was missed: +3.64 V, a pass, for a -1.68 V fail.)"""
    loop = systems.adaptive_loop(
        monitor=False, digital=blocks.Digital(0.0007, delay=True))
    fine = systems.simulate(loop, *systems.setpoint_steps(
        [1.0, 0.0], 1.0, dt=1e-5))
    truth = 24 - np.max(np.abs(fine.outputs['u']))
    assert truth < 0
    for dt in (0.01, 0.005, 0.001):
        t, v = systems.setpoint_steps([1.0, 0.0], 1.0, dt=dt)
        report = systems.verify({'adaptive': loop}, [{}], t, v,
                                {'volts': systems.requirements.peak('u', 24)})
        assert report.margins[0, 0, 0] == pytest.approx(truth, abs=1e-6), dt


def test_a_jump_instant_reports_the_value_after_the_jump():
    t, v = systems.setpoint_steps([0.0, 1.0], 0.5)
    resp = systems.simulate(systems.pid_loop(), t, v)
    k = int(np.flatnonzero(t == 0.5)[0])
    assert resp.inputs['v'][k] == 1.0 and resp.inputs['v'][k - 1] == 0.0
    # yr'' jumps with v at the instant; the angle does not.
    assert resp.outputs['yr_ddot'][k] == pytest.approx(
        systems.NOMINAL_GAINS['lam1'] * 1.0, rel=1e-6)


def test_steps_read_as_an_array_are_pythoncontrols_ramps():
    t, v = systems.setpoint_steps([1.0, 2.5, -1.0], 0.5)
    index = np.minimum(np.arange(t.size) // 100, 2)
    np.testing.assert_array_equal(np.asarray(v),
                                  np.array([1.0, 2.5, -1.0])[index])
    assert v.max() == 2.5 and v[0] == 1.0 and len(v) == t.size
    ramps = systems.simulate(systems.pid_loop(), t, np.asarray(v),
                             path='python-control')
    direct = ct.input_output_response(systems.pid_loop(), t, v,
                                      solve_ivp_method='LSODA',
                                      solve_ivp_kwargs={'rtol': 1e-8,
                                                        'atol': 1e-10})
    np.testing.assert_allclose(ramps.outputs['theta'],
                               direct.outputs['theta'], atol=1e-6)


def test_moves_start_at_the_jumps_whatever_the_spacing():
    from systems.loops.signals import moves, signals_of
    for dt in (0.005, 0.001):
        t, v = systems.setpoint_steps([1.0, 0.5], 0.5, dt=dt)
        resp = systems.simulate(systems.pid_loop(), t, v)
        times, signals = signals_of(resp)
        starts = [times[m.first] for m in moves(
            times, signals['v'], signals['theta'], signals.jumps['v'])]
        assert starts == pytest.approx([0.0, 0.5])


# -- the guard across pieces; sweeps of digital loops ------------------------

@pytest.mark.parametrize('route', ROUTES.values(), ids=ROUTES)
def test_a_digital_run_that_diverges_is_stopped(route):
    loop = systems.adaptive_loop(digital=0.001, monitor=False)
    t, v = systems.setpoint_steps([1.0], 2.0)
    with pytest.raises(systems.DivergenceError, match='diverged'):
        systems.simulate(loop, t, v, params={'sign_b0': -1.0}, **route)


@pytest.mark.parametrize('route', ROUTES.values(), ids=ROUTES)
def test_the_step_budget_counts_the_steps_of_every_piece(route):
    loop = systems.pid_loop(digital=0.001)
    t, v = systems.setpoint_steps([1.0], 1.0)
    with pytest.raises(systems.DivergenceError, match='step budget of 300'
                       ) as info:
        systems.simulate(loop, t, v, step_budget=300, **route)
    assert info.value.time < 0.5     # 300 steps: fewer than the samples


@pytest.mark.parametrize('route', ROUTES.values(), ids=ROUTES)
@pytest.mark.parametrize('make', [systems.adaptive_loop, systems.pid_loop])
def test_a_fast_sampled_run_is_no_stall(make, route):
    """Each sample restarts the solver (a few steps at order 1): the
    default budget allows for every stop, so a healthy loop sampled at
    10 kHz completes on every route."""
    from systems.simulation.schedule import restart_instants
    loop = make(digital=1e-4)
    t, v = systems.setpoint_steps([1.0, 0.5], 0.25)
    stops = restart_instants(loop, t[0], t[-1], v)
    assert stops.size == 5000       # the samples; the jump is one of them
    response = systems.simulate(loop, t, v, **route)
    assert np.isfinite(response.outputs).all()


@pytest.mark.parametrize('make', [systems.adaptive_loop, systems.pid_loop])
@pytest.mark.skipif(routes.named('CVODE').missing() is not None,
                    reason='CVODE is unavailable here')
def test_cvode_needs_the_allowance_per_sample(make):
    """On CVODE (it restarts at order 1 at each sample) the continuous
    pace alone would stop the same healthy 10 kHz run early: the
    allowance per stop is what lets it finish."""
    from systems.simulation import guard
    t, v = systems.setpoint_steps([1.0, 0.5], 0.25)
    with pytest.raises(systems.DivergenceError, match='stalled'):
        systems.simulate(make(digital=1e-4), t, v, solve_ivp_method='CVODE',
                         step_budget=guard.default_step_budget(t[0], t[-1]))


def test_a_stuck_digital_run_still_stalls():
    """The allowance per sample does not hide a loop whose steps have
    collapsed (a current loop's Ti near zero, sampled at 1 kHz)."""
    t, v = systems.setpoint_steps([1.0], 5.0)
    with pytest.raises(systems.DivergenceError, match='stalled') as info:
        systems.simulate(systems.pid_loop(digital=0.001), t, v,
                         params={'Ti': 1e-7})
    assert info.value.time < 0.5


def test_record_keys_cover_the_period_method_and_delay():
    from systems.sweeps.fingerprint import loop_fingerprint
    keys = {loop_fingerprint(systems.pid_loop(digital=digital))
            for digital in (0.001, 0.002, blocks.Digital(0.001, delay=True),
                            blocks.Digital(0.001, method='hold'))}
    assert len(keys) == 4
    assert loop_fingerprint(systems.pid_loop(digital=0.001)) == \
        loop_fingerprint(systems.pid_loop(digital=0.001))


def test_verify_over_periods():
    from systems.requirements import peak
    loops = {f'{1e3 * period:g} ms': systems.pid_loop(digital=period)
             for period in (0.001, 0.004)}
    t, v = systems.setpoint_steps([1.0], 1.0)
    report = systems.verify(loops, [systems.physical_variant()], t, v,
                            {'current': peak('i', 10.0)})
    assert report.margins.shape == (2, 1, 1)
    for k, loop in enumerate(loops.values()):
        resp = systems.simulate(loop, *systems.requirements.verification
                                .refine(t, v))
        assert report.margins[k, 0, 0] == pytest.approx(
            peak('i', 10.0).margin(resp), rel=1e-12)


def test_a_change_during_a_digital_run_samples_once():
    """The run continues at the change: the samples at its instant are
    not run twice (a change to the same values is no change)."""
    loop = systems.pid_loop(digital=0.001)
    t, v = systems.setpoint_steps([1.0], 0.1, dt=0.001)
    plain = systems.simulate(loop, t, v, path='numpy')
    changed = systems.simulate_with_change(
        loop, t, v, 0.05, {'pid_kp': systems.pid_gains()['pid_kp']},
        path='numpy')
    np.testing.assert_allclose(changed.outputs['theta'],
                               plain.outputs['theta'], atol=1e-9)
