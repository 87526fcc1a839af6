"""The fast path gives python-control's answer, on every loop we build.

No timings here (benchmarks/bench_simulate.py measures them): each test
compares `systems.simulation.numpy_path` with `control.input_output_response`
on the same interconnect, solver and tolerances.
"""

import gc
import math
import weakref

import control as ct
import numpy as np
import pytest

import blocks
import systems
from systems.errors import (
    AlgebraicLoopError,
    RouteNotApplicableError,
    SimulationError,
)
from systems.simulation import diagram
from systems.simulation.numpy_path import numpy_loop

from .conftest import scaled_difference

TIMEPTS, V = systems.setpoint_steps([1.0, 0.5], hold=0.5)
OPTIONS = {'solve_ivp_method': 'LSODA',
           'solve_ivp_kwargs': {'rtol': 1e-8, 'atol': 1e-10}}
HALF = {key: systems.NOMINAL_PLANT[key] / 2 for key in ('a1', 'a2', 'b0')}


def initial_state(loop):
    """Zero, but the adaptive law's estimates at half the true values."""
    return systems.initial_state(
        loop, HALF if systems.takes_estimates(loop) else None)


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
    resp = numpy_loop(loop).simulate(TIMEPTS, V, x0, params=params,
                                       vectorized_jacobian=False, **OPTIONS)
    assert_same_response(resp, reference, 1e-12)


def test_broadcast_jacobian_agrees_to_solver_accuracy(toolbox_case):
    loop, x0, params, reference = toolbox_case
    resp = numpy_loop(loop).simulate(TIMEPTS, V, x0, params=params,
                                       **OPTIONS)
    assert_same_response(resp, reference, 1e-6)
    assert resp.outputs['theta'].shape == TIMEPTS.shape


def test_evaluation_order_of_the_adaptive_loop():
    compiled = numpy_loop(systems.adaptive_loop())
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
    compiled = numpy_loop(loop)
    resp = compiled.simulate(timepts, r, [0.3, 0.0, 0.0], params=params,
                             vectorized_jacobian=False, **OPTIONS)
    assert_same_response(resp, reference, 1e-12)
    # Plain blocks declare nothing, so nothing is assumed of them: their
    # outputs are rebuilt one time point at a time (one of them would give
    # a wrong answer for an array, another refuses arrays); the linear
    # block in one product.
    assert compiled.output_modes == {'total': 'column', 'squash': 'column',
                                     'pd': 'column', 'prefilter': 'vector'}
    assert compiled.order.index('squash') < compiled.order.index('total')
    assert not compiled.feedthrough['prefilter']
    assert_same_response(compiled.simulate(timepts, r, [0.3, 0.0, 0.0],
                                           params=params, **OPTIONS),
                         reference, 1e-6)


def test_default_solver_is_python_controls():
    loop = user_loop()
    timepts = np.linspace(0, 1, 51)
    reference = ct.input_output_response(loop, timepts, 1.0, 0.1)
    assert_same_response(numpy_loop(loop).simulate(timepts, 1.0, 0.1),
                         reference, 1e-12)


# -- where the fast path does not apply ------------------------------------

def _reads_u_but_ignores_it(t, x, u, params):
    return [x[0] + 0 * u[0]]


def _lag_and_gain(output):
    lag = ct.nlsys(lambda t, x, u, p: [-x[0] + u[0]], output,
                   inputs=['w'], outputs=['y'], states=1, name='lag')
    gain = ct.nlsys(None, lambda t, x, u, p: [-2 * u[0]], inputs=['y'],
                    outputs=['w'], name='gain')
    return ct.interconnect([lag, gain], inputs=[], outputs=['y'])


def test_a_cycle_of_the_conservative_reading_is_swept_as_python_control():
    # The lag's output function takes u, so it is read as feedthrough:
    # lag and gain form a cycle, which is swept, not refused.
    loop = _lag_and_gain(_reads_u_but_ignores_it)
    compiled = numpy_loop(loop)
    assert compiled.cycles == [['lag', 'gain']]
    assert diagram.feedthrough_cycles(loop) == [['lag', 'gain']]
    assert compiled.diagram.stages[-1] == diagram.Stage((0, 1), True)
    timepts = np.linspace(0, 2, 41)
    reference = ct.input_output_response(loop, timepts, 0, [1.0],
                                         **OPTIONS)
    resp = compiled.simulate(timepts, 0, [1.0], vectorized_jacobian=False,
                             **OPTIONS)
    assert_same_response(resp, reference, 1e-12)
    np.testing.assert_allclose(resp.outputs['y'], np.exp(-3 * timepts),
                               rtol=1e-6)
    # Declared without feedthrough (a Block), the same loop has no cycle.
    lag = blocks.Block(None, lambda t, x, u, p: [-x[0] + u[0]],
                       lambda t, x, u, p: [x[0]], inputs=['w'],
                       outputs=['y'], states=['x'], name='lag',
                       feedthrough=False)
    gain = loop.syslist[1]
    declared = ct.interconnect([lag, gain], inputs=[], outputs=['y'])
    assert numpy_loop(declared).order == ['lag', 'gain']
    assert diagram.feedthrough_cycles(declared) == []


def test_a_cycle_of_blocks_but_not_of_signals_settles():
    # 'source' declares that its output 's' (its state) reads no input,
    # its output 'f' reads 'w'; 'relay' feeds 's' back as 'w'.  Block by
    # block that is a cycle, swept; signal by signal there is none (no
    # algebraic loop), and the sweeps settle on python-control's answer.
    source = blocks.Block(None, lambda t, x, u, p: [u[0] - x[0]],
                          lambda t, x, u, p: [x[0], x[0] + u[0]],
                          inputs=['w'], outputs=['s', 'f'], states=['x'],
                          name='source', feedthrough={'f': ['w']})
    relay = ct.nlsys(None, lambda t, x, u, p: [np.cos(u[0])],
                     inputs=['s'], outputs=['w'], name='relay')
    loop = ct.interconnect([source, relay], inputs=[], outputs=['f'])
    compiled = numpy_loop(loop)
    assert compiled.cycles == [['source', 'relay']]
    assert diagram.feedthrough_cycles(loop) == []
    timepts = np.linspace(0, 2, 21)
    reference = ct.input_output_response(loop, timepts, 0, [0.3],
                                         **OPTIONS)
    resp = compiled.simulate(timepts, 0, [0.3], vectorized_jacobian=False,
                             **OPTIONS)
    assert_same_response(resp, reference, 1e-12)


def test_a_true_algebraic_loop_names_its_blocks():
    # y = 2 w + 1 and w = y/2: y = y + 1 has no solution (python-control
    # raises a plain RuntimeError).
    plus = ct.nlsys(None, lambda t, x, u, p: [2 * u[0] + 1], inputs=['w'],
                    outputs=['y'], name='plus')
    back = ct.nlsys(None, lambda t, x, u, p: [0.5 * u[0]], inputs=['y'],
                    outputs=['w'], name='back')
    lag = ct.nlsys(lambda t, x, u, p: [u[0] - x[0]], None, inputs=['y'],
                   outputs=['z'], states=1, name='lag')
    loop = ct.interconnect([plus, back, lag],
                           connections=[['plus.w', 'back.w'],
                                        ['back.y', 'plus.y'],
                                        ['lag.y', 'plus.y']],
                           inputs=[], outputs=['z'])
    timepts = np.linspace(0, 1, 11)
    with pytest.raises(RuntimeError, match='algebraic loop detected'):
        ct.input_output_response(loop, timepts, 0, 0.0)
    with pytest.raises(AlgebraicLoopError) as info:
        numpy_loop(loop).simulate(timepts, 0, 0.0)
    assert info.value.blocks == ['plus', 'back']
    assert "'plus', 'back'" in str(info.value)
    assert diagram.feedthrough_cycles(loop) == [['plus', 'back']]


def test_a_solver_failure_is_a_simulation_error_with_its_message():
    blowup = ct.nlsys(lambda t, x, u, p: [x[0] ** 2], None, inputs=[],
                      outputs=['x'], states=1, name='blowup')
    loop = ct.interconnect([blowup], inputs=[], outputs=['x'])
    timepts = np.linspace(0, 2, 21)
    with pytest.raises(RuntimeError) as python_control:
        ct.input_output_response(loop, timepts, 0, 1.0)
    with pytest.raises(SimulationError) as ours:
        numpy_loop(loop).simulate(timepts, 0, 1.0)
    assert str(ours.value) == str(python_control.value)
    assert str(ours.value).startswith('solve_ivp failed: ')
    resp = numpy_loop(loop).simulate(timepts, 0, 1.0, ignore_errors=True)
    assert not resp.success and resp.message == str(python_control.value)


def test_the_analysis_is_kept_per_loop_and_lets_the_loop_go():
    loop = systems.pid_loop()
    first, second = numpy_loop(loop), numpy_loop(loop)
    assert first is not second and first.diagram is second.diagram
    # A change of the maps is a new analysis.
    loop.output_map = loop.output_map.copy()
    loop.output_map[0] *= 2
    assert numpy_loop(loop).diagram is not first.diagram
    alive = weakref.ref(loop)
    del loop, first, second
    gc.collect()
    assert alive() is None


def test_other_systems_are_refused():
    with pytest.raises(RouteNotApplicableError,
                       match='not an InterconnectedSys'):
        numpy_loop(blocks.arm(1.0, 1.0, 1.0))
    discrete = ct.nlsys(lambda t, x, u, p: [0.5 * x[0] + u[0]], None,
                        inputs=['u'], outputs=['y'], states=1, dt=0.1,
                        name='d')
    with pytest.raises(RouteNotApplicableError, match='discrete'):
        numpy_loop(ct.interconnect([discrete], inputs=['u'],
                                     outputs=['y']))


def test_feedthrough_is_read_from_the_declarations_alone():
    # A plain output function is taken to read its inputs, whatever its
    # code; linear blocks by their D; a Block as it declares.
    ignores_u = ct.nlsys(None, lambda t, x, u, p: [x[0], p['k']],
                         inputs=['a'], outputs=['b', 'c'],
                         params={'k': 1.0}, name='ignores_u')
    states_out = ct.nlsys(lambda t, x, u, p: [u[0] - x[0]], None,
                          inputs=['b'], outputs=['a'], states=1,
                          name='states_out')
    no_d = ct.ss(-1.0, 1.0, 1.0, 0.0, inputs='c', outputs='d', name='no_d')
    with_d = ct.ss(-1.0, 1.0, 1.0, 0.5, inputs='d', outputs='e',
                   name='with_d')
    partial = blocks.Block(None, lambda t, x, u, p: [u[0] - x[0]],
                           lambda t, x, u, p: [x[0], u[0]], inputs=['e'],
                           outputs=['f', 'g'], states=['s'], name='partial',
                           feedthrough={'g': ['e']})
    loop = ct.interconnect([ignores_u, states_out, no_d, with_d, partial],
                           inputs=[], outputs=['f', 'g'])
    compiled = numpy_loop(loop)
    assert compiled.feedthrough == {
        'ignores_u': True, 'states_out': False, 'no_d': False,
        'with_d': True, 'partial': True}
    assert compiled.cycles == []
    assert compiled.order[:2] == ['states_out', 'no_d']
    rows = {b.name: b.declaration.feedthrough.tolist()
            for b in compiled.diagram.blocks}
    assert rows['partial'] == [[False], [True]]


def test_initial_states_and_inputs_are_checked():
    compiled = numpy_loop(systems.pid_loop())
    with pytest.raises(ValueError, match='initial_state'):
        compiled.simulate(TIMEPTS, V, np.zeros(3))
    with pytest.raises(ValueError, match='one value per time point'):
        compiled.simulate(TIMEPTS, np.zeros(5))
    with pytest.raises(ValueError, match='initial_state'):
        compiled.simulate_batch(TIMEPTS, V, np.zeros((2, compiled.nstates)),
                                [{}, {}, {}])


def test_time_points_of_the_response_are_checked_as_solve_ivp_does():
    compiled = numpy_loop(systems.pid_loop())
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
    resp = numpy_loop(loop).simulate(TIMEPTS, V, t_eval=None,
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
    compiled = numpy_loop(systems.pid_loop())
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
    compiled = numpy_loop(loop)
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


def test_only_a_declared_vectorized_block_is_called_over_all_columns():
    """Broadcasting is declared (`Block(vectorized=True)`), never tried."""
    sensor = blocks.angle_sensor(noise_std=1e-3, seed=3, duration=2.0)
    loop = systems.pid_loop(sensor=sensor)
    compiled = numpy_loop(loop)
    compiled.simulate(TIMEPTS, V, 0.0, **OPTIONS)
    assert compiled.output_modes['angle_sensor'] == 'vector'
    plain = ct.nlsys(None, sensor.outfcn, inputs=['theta'],
                     outputs=['theta_meas'],
                     params=dict(sensor.params), name='angle_sensor')
    assert not blocks.declaration(plain).vectorized
    compiled = numpy_loop(systems.pid_loop(sensor=plain))
    compiled.simulate(TIMEPTS, V, 0.0, **OPTIONS)
    assert compiled.output_modes['angle_sensor'] == 'column'
