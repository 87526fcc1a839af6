"""The fast path gives python-control's answer, on every loop we build.

No timings here (benchmarks/bench_simulate.py measures them): each test
compares `systems.fast` with `control.input_output_response` on the same
interconnect, solver and tolerances.
"""

import math

import control as ct
import numpy as np
import pytest

import blocks
import systems
from systems import fast
from systems.fast import NotCompilableError, compile_loop

TIMEPTS, V = systems.setpoint_steps([1.0, 0.5], hold=0.5)
OPTIONS = {'solve_ivp_method': 'LSODA',
           'solve_ivp_kwargs': {'rtol': 1e-8, 'atol': 1e-10}}
HALF = {key: systems.NOMINAL_PLANT[key] / 2 for key in ('a1', 'a2', 'b0')}


def initial_state(loop):
    """Zero, but the adaptive law's estimates at half the true values."""
    x0 = np.zeros(loop.nstates)
    estimates = {**HALF, 'p': 2 / systems.NOMINAL_PLANT['b0']}
    for key, signal in zip(('a1', 'a2', 'b0', 'p'), blocks.ESTIMATE_SIGNALS,
                           strict=True):
        label = f'adaptive_law_{signal}'
        if label in loop.state_labels:
            x0[loop.state_labels.index(label)] = estimates[key]
    return x0


def scaled_difference(a, b):
    """Largest |a - b| over rows, each scaled by max(1, max |a|)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    scale = np.maximum(1.0, np.max(np.abs(a), axis=1, keepdims=True))
    return float(np.max(np.abs(a - b) / scale))


def assert_same_response(fast_resp, ct_resp, tol):
    assert fast_resp.output_labels == ct_resp.output_labels
    assert fast_resp.state_labels == ct_resp.state_labels
    assert fast_resp.input_labels == ct_resp.input_labels
    assert fast_resp.y.shape == ct_resp.y.shape
    assert fast_resp.x.shape == ct_resp.x.shape
    assert fast_resp.sysname == ct_resp.sysname
    assert fast_resp.params == ct_resp.params
    np.testing.assert_array_equal(fast_resp.t, ct_resp.t)
    np.testing.assert_array_equal(fast_resp.u, ct_resp.u)
    assert scaled_difference(ct_resp.x, fast_resp.x) <= tol
    assert scaled_difference(ct_resp.y, fast_resp.y) <= tol


def sensor_loop():
    angle_sensor = pytest.importorskip('blocks.angle_sensor').angle_sensor
    return systems.pid_loop(sensor=angle_sensor(noise_std=1e-3, seed=3,
                                                duration=2.0))


LOOPS = {
    'adaptive': systems.adaptive_loop,
    'adaptive, ideal current': lambda: systems.adaptive_loop(
        ideal_current=True),
    'adaptive, no monitor, voltage limit': lambda: systems.adaptive_loop(
        monitor=False, gains={'u_max': 20.0}),
    'pid': systems.pid_loop,
    'pid, ideal current': lambda: systems.pid_loop(ideal_current=True),
    'pid, angle sensor': sensor_loop,
}


@pytest.fixture(scope='module', params=list(LOOPS))
def toolbox_case(request):
    loop = LOOPS[request.param]()
    x0 = initial_state(loop)
    params = {'a1': 1.5 * systems.NOMINAL_PLANT['a1']}
    reference = ct.input_output_response(loop, TIMEPTS, V, x0,
                                         t_eval=TIMEPTS, params=params,
                                         **OPTIONS)
    return loop, x0, params, reference


def test_same_solver_calls_give_python_controls_answer(toolbox_case):
    # With LSODA's own Jacobian every solver call is python-control's.
    loop, x0, params, reference = toolbox_case
    resp = compile_loop(loop).simulate(TIMEPTS, V, x0, params=params,
                                       vectorized_jacobian=False, **OPTIONS)
    assert_same_response(resp, reference, 1e-12)


def test_broadcast_jacobian_agrees_to_solver_accuracy(toolbox_case):
    loop, x0, params, reference = toolbox_case
    resp = compile_loop(loop).simulate(TIMEPTS, V, x0, params=params,
                                       **OPTIONS)
    assert_same_response(resp, reference, 1e-6)
    assert resp.outputs['theta'].shape == TIMEPTS.shape


def test_evaluation_order_of_the_adaptive_loop():
    compiled = compile_loop(systems.adaptive_loop())
    # Outputs equal to states (filters, arm, motor) and a monitor whose
    # output function reads its inputs.
    assert compiled.feedthrough == {
        'reference': True, 'kfilters': False, 'adaptive_law': True,
        'arm': False, 'motor': False, 'current_pi': True, 'monitor': True}
    order = compiled.order
    assert order.index('reference') < order.index('adaptive_law') \
        < order.index('current_pi')
    assert 'monitor' in repr(compiled)


# -- a user's loop: linear prefilter, summing junction, saturation --------

def _pendulum_update(t, x, u, params):
    return [x[1], -params['k'] * np.sin(x[0]) - params['c'] * x[1] + u[0]]


def _pd_output(t, x, u, params):
    force = params['kp'] * u[0] - params['kd'] * u[1]
    return [np.clip(force, -params['f_max'], params['f_max'])]


def _scalar_only(t, x, u, params):
    # math.tanh refuses arrays: rebuilt one time point at a time.
    return [math.tanh(u[0]) * params['k']]


def _wrong_broadcast(t, x, u, params):
    # Correct for one time point, wrong for an array: sums every column.
    return [np.sum(u)]


def user_loop():
    prefilter = ct.ss(-10.0, 10.0, 1.0, 0.0, inputs='r', outputs='rf',
                      states='xf', name='prefilter')
    pd = ct.nlsys(None, _pd_output, inputs=['e', 'qd'], outputs=['f'],
                  params={'kp': 10.0, 'kd': 2.0, 'f_max': 3.0}, name='pd')
    pendulum = ct.nlsys(_pendulum_update, None, inputs=['f'],
                        outputs=['q', 'qd'], states=['q', 'qd'],
                        params={'k': 4.0, 'c': 0.5}, name='pendulum')
    # Shares 'k' with the pendulum: python-control's flat namespace.
    squash = ct.nlsys(None, _scalar_only, inputs=['q'], outputs=['s'],
                      params={'k': 1.0}, name='squash')
    total = ct.nlsys(None, _wrong_broadcast, inputs=['a', 'b'],
                     outputs=['total'], name='total')
    return ct.interconnect(
        [total, squash, pd, pendulum, prefilter],
        connections=[['pd.e', 'prefilter.rf', '-pendulum.q'],
                     ['pd.qd', 'pendulum.qd'], ['pendulum.f', 'pd.f'],
                     ['squash.q', 'pendulum.q'], ['total.a', 'squash.s'],
                     ['total.b', 'pd.f']],
        inplist=['prefilter.r'], inputs=['r'],
        outlist=['pendulum.q', 'pd.f', 'squash.s', 'total.total', 'pd.e'],
        outputs=['q', 'f', 's', 'total', 'e'], name='user_loop')


@pytest.mark.parametrize('params', [None, {'k': 2.0, 'f_max': 1.0}])
def test_a_users_loop(params):
    loop = user_loop()
    timepts = np.linspace(0, 3, 301)
    r = np.where(timepts < 1.0, 0.0, 1.2)
    reference = ct.input_output_response(
        loop, timepts, r, [0.3, 0.0, 0.0], params=params, **OPTIONS)
    compiled = compile_loop(loop)
    resp = compiled.simulate(timepts, r, [0.3, 0.0, 0.0], params=params,
                             vectorized_jacobian=False, **OPTIONS)
    assert_same_response(resp, reference, 1e-12)
    # Outputs rebuilt in one call where the block broadcasts, per time
    # point where it refuses arrays or gives a wrong answer for them.
    assert compiled.output_modes == {'total': 'column', 'squash': 'column',
                                     'pd': 'vector', 'prefilter': 'vector'}
    assert compiled.order.index('squash') < compiled.order.index('total')
    assert not compiled.feedthrough['prefilter']
    assert_same_response(compiled.simulate(timepts, r, [0.3, 0.0, 0.0],
                                           params=params, **OPTIONS),
                         reference, 1e-6)


def test_default_solver_is_python_controls():
    loop = user_loop()
    timepts = np.linspace(0, 1, 51)
    reference = ct.input_output_response(loop, timepts, 1.0, 0.1)
    assert_same_response(compile_loop(loop).simulate(timepts, 1.0, 0.1),
                         reference, 1e-12)


# -- where the fast path does not apply ------------------------------------

def _reads_u_but_ignores_it(t, x, u, params):
    return [x[0] + 0 * u[0]]


def test_a_cycle_through_feedthrough_blocks_is_refused_with_a_reason():
    lag = ct.nlsys(lambda t, x, u, p: [-x[0] + u[0]], _reads_u_but_ignores_it,
                   inputs=['w'], outputs=['y'], states=1, name='lag')
    gain = ct.nlsys(None, lambda t, x, u, p: [-2 * u[0]], inputs=['y'],
                    outputs=['w'], name='gain')
    loop = ct.interconnect([lag, gain], inputs=[], outputs=['y'])
    with pytest.raises(NotCompilableError, match="'lag', 'gain'") as info:
        compile_loop(loop)
    assert 'cycle' in info.value.reason
    # The same loop with an output function that does not read u compiles.
    lag_ok = ct.nlsys(lag.updfcn, lambda t, x, u, p: [x[0]], inputs=['w'],
                      outputs=['y'], states=1, name='lag')
    compiled = compile_loop(ct.interconnect([lag_ok, gain], inputs=[],
                                            outputs=['y']))
    assert compiled.order == ['lag', 'gain']


def test_other_systems_are_refused():
    with pytest.raises(NotCompilableError, match='not an InterconnectedSys'):
        compile_loop(blocks.arm(1.0, 1.0, 1.0))
    discrete = ct.nlsys(lambda t, x, u, p: [0.5 * x[0] + u[0]], None,
                        inputs=['u'], outputs=['y'], states=1, dt=0.1,
                        name='d')
    with pytest.raises(NotCompilableError, match='discrete'):
        compile_loop(ct.interconnect([discrete], inputs=['u'],
                                     outputs=['y']))


def test_feedthrough_is_proved_from_the_bytecode():
    def captured(t, x, u, params):
        def inner():
            return u[0]
        return [inner()]

    assert fast._reads_input(lambda t, x, u, p: u)
    assert fast._reads_input(captured)
    assert fast._reads_input(lambda *args: args[2])
    assert fast._reads_input(lambda t, x, u, p: locals()['u'])
    assert not fast._reads_input(lambda t, x, u, p: [x[0], p['k']])


# -- batches ---------------------------------------------------------------

@pytest.mark.filterwarnings('ignore:invalid value:RuntimeWarning')
def test_a_batch_equals_separate_runs_and_isolates_a_failure():
    loop = systems.pid_loop()
    compiled = compile_loop(loop)
    variants = [systems.physical_variant(payload=2), {'kp': 30.0},
                {'pid_tf': 0.0},            # 0/0 in the PID filter: fails
                systems.physical_variant(friction=3, resistance=1.2)]
    x0 = initial_state(loop)
    batch = compiled.simulate_batch(TIMEPTS, V, x0, variants, batch_size=4,
                                    return_exceptions=True, **OPTIONS)
    assert isinstance(batch[2], RuntimeError)
    for k in (0, 1, 3):
        alone = compiled.simulate(TIMEPTS, V, x0, params=dict(variants[k]),
                                  **OPTIONS)
        assert batch[k].params == dict(variants[k])
        assert batch[k].output_labels == alone.output_labels
        assert scaled_difference(alone.y, batch[k].y) <= 1e-6
        expected, got = systems.metrics(alone), systems.metrics(batch[k])
        for key, value in expected.items():
            assert got[key] == pytest.approx(value, rel=1e-6, abs=1e-9), key
    outcomes = [entry['outcome'] for entry in compiled.batch_log]
    assert outcomes[0] == 'failed' and outcomes[-1] == 'done'
    with pytest.raises(RuntimeError, match='solve_ivp failed'):
        compiled.simulate_batch(TIMEPTS, V, x0, variants[2:3], **OPTIONS)


def test_a_batch_of_the_adaptive_loop_matches_python_control():
    loop = systems.adaptive_loop()
    variants = systems.random_variants(3, seed=2, payload=(0.5, 2.0),
                                       friction=(0.5, 2.0))
    x0 = initial_state(loop)
    compiled = compile_loop(loop)
    batch = compiled.simulate_batch(TIMEPTS, V, x0, variants, **OPTIONS)
    reference = ct.input_output_response(
        loop, TIMEPTS, V, x0, t_eval=TIMEPTS, params=dict(variants[1]),
        **OPTIONS)
    assert scaled_difference(reference.y, batch[1].y) <= 1e-6
    # The first variant runs alone (it measures a run apart), the rest
    # together unless that was measured to cost more than apart.
    log = compiled.batch_log
    assert log[0]['variants'] == [0] and log[1]['variants'] == [1, 2]
    assert log[1]['outcome'] in ('done', 'aborted')
    done = sorted(v for e in log if e['outcome'] == 'done'
                  for v in e['variants'])
    assert done == [0, 1, 2]


def test_batch_size_model():
    single = {'elapsed': 1.0, 'calls': 1000}
    # Variants that share no steps: apart is best.
    stopped = {'elapsed': 8.0, 'calls': 8000, 'progress': 1.0}
    assert fast._smaller_batch(8, stopped, single) == 1
    # Shared steps and cheap wide calls: the largest batch tried below 8.
    stopped = {'elapsed': 0.6, 'calls': 300, 'progress': 0.25}
    assert fast._smaller_batch(8, stopped, single) == 7
    # Not started: one batched call cost as much as the calls apart.
    stopped = {'elapsed': 0.0, 'calls': 0, 'progress': 0.0}
    assert fast._smaller_batch(8, stopped, single) == 1


def test_initial_states_and_inputs_are_checked():
    compiled = compile_loop(systems.pid_loop())
    with pytest.raises(ValueError, match='initial_state'):
        compiled.simulate(TIMEPTS, V, np.zeros(3))
    with pytest.raises(ValueError, match='inputs'):
        compiled.simulate(TIMEPTS, np.zeros(5))
    with pytest.raises(ValueError, match='initial_state'):
        compiled.simulate_batch(TIMEPTS, V, np.zeros((2, compiled.nstates)),
                                [{}, {}, {}])


def test_time_points_of_the_response_are_checked_as_solve_ivp_does():
    compiled = compile_loop(systems.pid_loop())
    with pytest.raises(ValueError, match='within'):
        compiled.simulate(TIMEPTS, V, t_eval=[0.0, TIMEPTS[-1] + 1.0])
    with pytest.raises(ValueError, match='sorted'):
        compiled.simulate(TIMEPTS, V, t_eval=[0.2, 0.1])
    with pytest.raises(ValueError, match='1-dimensional'):
        compiled.simulate(TIMEPTS, V, t_eval=[[0.1]])


def test_without_time_points_the_response_is_at_the_solvers_steps():
    loop = systems.pid_loop()
    reference = ct.input_output_response(loop, TIMEPTS, V, t_eval=None,
                                         **OPTIONS)
    resp = compile_loop(loop).simulate(TIMEPTS, V, t_eval=None,
                                       vectorized_jacobian=False, **OPTIONS)
    np.testing.assert_array_equal(resp.t, reference.t)
    assert_same_response(resp, reference, 1e-12)


class _StopAt:
    """A step check that records its calls and raises past a time."""

    def __init__(self, t_stop):
        self.t_stop, self.times = t_stop, []

    def __call__(self, t, x):
        self.times.append(t)
        if t > self.t_stop:
            raise ArithmeticError(f"stopped at {t}")


@pytest.mark.parametrize('events', [False, True])
def test_the_step_check_runs_after_every_step_and_may_stop_the_run(events):
    # With solve_ivp's events (only its driver handles them) the check
    # runs as one more event; the same steps either way.
    compiled = compile_loop(systems.pid_loop())
    kwargs = dict(OPTIONS['solve_ivp_kwargs'])
    if events:
        kwargs['events'] = lambda t, x: 1.0
    check = _StopAt(np.inf)
    steps = compiled.simulate(TIMEPTS, V, t_eval=None, step_check=check,
                              solve_ivp_method='LSODA',
                              solve_ivp_kwargs=kwargs)
    assert check.times == list(steps.t)         # the start, then steps
    with pytest.raises(ArithmeticError, match='stopped at'):
        compiled.simulate(TIMEPTS, V, step_check=_StopAt(0.3),
                          solve_ivp_method='LSODA', solve_ivp_kwargs=kwargs)


@pytest.mark.parametrize('make_loop', [systems.adaptive_loop,
                                       systems.pid_loop, user_loop])
def test_the_jacobian_pattern_covers_every_nonzero_entry(make_loop):
    """Entries outside the pattern derived from the diagram are zero."""
    loop = make_loop()
    compiled = compile_loop(loop)
    n = loop.nstates
    f = compiled.rhs(TIMEPTS, np.ones_like(TIMEPTS))
    rng = np.random.default_rng(4)
    for _ in range(5):
        x = rng.normal(size=n)
        f0 = f(0.3, x)
        for j in range(n):
            step = np.zeros(n)
            step[j] = 1e-6
            nonzero = f(0.3, x + step) != f0
            assert not np.any(nonzero & ~compiled.pattern[:, j]), j
    lower, upper = compiled.bands
    rows, cols = np.nonzero(compiled.pattern)
    assert lower == max(0, (rows - cols).max())
    assert upper == max(0, (cols - rows).max())
    if make_loop is systems.adaptive_loop:
        # The monitor reads every state; the filters read the arm's angle.
        assert compiled.bands == (n - 1, 12)


def _refuses_a_start_off_zero(t, X):
    """Checks the initial angles: a batch names its variants at fault."""
    if t > 0:
        return
    off = np.flatnonzero(X[:, THETA] != 0.0)
    if off.size and X.shape[0] > 1:
        raise fast.VariantsFailedError(off, "starts off zero")
    if off.size:
        raise ArithmeticError("this variant starts off zero")


THETA = systems.pid_loop().state_labels.index('arm_theta')


def test_a_batch_step_check_names_the_variants_at_fault():
    loop = systems.pid_loop()
    compiled = compile_loop(loop)
    # The variants differ in their initial angle only: 0, 0.1, 0.
    x0 = np.zeros((3, loop.nstates))
    x0[1, THETA] = 0.1
    results = compiled.simulate_batch(
        TIMEPTS, V, x0, [{}, {}, {}], batch_size=3, return_exceptions=True,
        new_step_check=lambda: _refuses_a_start_off_zero, **OPTIONS)
    assert isinstance(results[1], ArithmeticError)
    assert not isinstance(results[0], Exception)
    assert not isinstance(results[2], Exception)
    log = compiled.batch_log
    assert log[0]['outcome'] == 'failed' and log[1]['variants'] == [1]


@pytest.mark.parametrize('t_eval', ['T', None])
def test_a_batch_stopped_for_its_cost_goes_on_from_where_it_stopped(t_eval):
    # One variant adapts fast and needs several times the steps of the
    # others: the batch is stopped once it costs more than running its
    # variants apart, and they go on from its last step, not from 0.
    loop = systems.adaptive_loop(monitor=False)
    compiled = compile_loop(loop)
    x0 = initial_state(loop)
    variants = [{}] * 15 + [{'gamma_p': 50.0, 'Gamma': 50.0}]
    batch = compiled.simulate_batch(TIMEPTS, V, x0, variants, t_eval=t_eval,
                                    **OPTIONS)
    log = compiled.batch_log
    stopped = [e for e in log if e['outcome'] == 'aborted' and e['calls']]
    assert stopped and stopped[0]['progress'] > 0
    later = [e for e in log if e['start'] > 0]
    assert later[0]['start'] == pytest.approx(
        stopped[0]['progress'] * TIMEPTS[-1])         # its last step
    done = sorted(v for e in log if e['outcome'] == 'done'
                  for v in e['variants'])
    assert done == list(range(len(variants)))
    for k in (0, 15):
        alone = compiled.simulate(TIMEPTS, V, x0, params=variants[k],
                                  t_eval=t_eval, **OPTIONS)
        if t_eval is None:      # at the solver's steps, pieced together
            t = batch[k].t
            assert t[0] == TIMEPTS[0] and t[-1] == TIMEPTS[-1]
            assert np.all(np.diff(t) > 0)
            assert scaled_difference(alone.x[:, -1:],
                                     batch[k].x[:, -1:]) <= 1e-5
            continue
        np.testing.assert_array_equal(batch[k].t, TIMEPTS)
        assert scaled_difference(alone.y, batch[k].y) <= 1e-5
        assert scaled_difference(alone.x, batch[k].x) <= 1e-5
