"""The compiled path gives python-control's answer, compiled once.

Each loop whose blocks all have kernels is run by `systems.simulation.compiled`
(kernels and generated right-hand side in numba, CVODE's BDF) and by
`control.input_output_response` (LSODA) at the same tolerances; the two
must agree to 1e-6 (scaled), the solvers' own accuracy at rtol 1e-8.
No timings here: benchmarks/bench_simulate.py measures them.
"""

import control as ct
import numpy as np
import pytest

import blocks
import systems
from systems.simulation import compiled, routes
from systems.simulation.routes import choose

from .conftest import scaled_difference

pytestmark = pytest.mark.skipif(
    compiled.unavailable() is not None,
    reason=f"compiled path unavailable: {compiled.unavailable()}")

#: CVODE's own behaviour (one check per step; the default route); the
#: odeint route is tested in tests/test_routes.py.
needs_cvode = pytest.mark.skipif(
    systems.simulation.routes.named('CVODE').missing() is not None,
    reason="CVODE unavailable: "
           f"{systems.simulation.routes.named('CVODE').missing()}")

# Samples, not steps: these tests compare with python-control's own
# response, which interpolates its inputs linearly.
TIMEPTS, V = systems.setpoint_steps([1.0, 0.5], hold=1.0)
V = np.asarray(V)
TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}
BUDGET = 1e7
HALF = {key: systems.NOMINAL_PLANT[key] / 2 for key in ('a1', 'a2', 'b0')}


def x0_of(loop):
    return systems.initial_state(
        loop, HALF if systems.takes_estimates(loop) else None)


def run(loop, params=None, x0=None, bounds=None, timepts=TIMEPTS, v=V):
    kernel_loop = routes.compiled_runner(loop)
    x0 = x0_of(loop) if x0 is None else x0
    bounds = np.full(loop.nstates, 1e9) if bounds is None else bounds
    return kernel_loop.run(timepts, np.reshape(v, (1, -1)), x0,
                           kernel_loop.packed(params), bounds=bounds,
                           budget=BUDGET, **TOLERANCES)


def _p_output(t, yr, theta, K):
    """A user's proportional controller, as a kernel (importable)."""
    return (K * (yr - theta),)


def user_p_controller(K=8.0):
    return blocks.Block(blocks.Kernel(params=('K',), output=_p_output),
                        inputs=['yr', 'theta'], outputs=['i_ref'],
                        params={'K': K}, name='p_controller')


LOOPS = {
    'adaptive': systems.adaptive_loop,
    'adaptive, ideal current': lambda: systems.adaptive_loop(
        ideal_current=True),
    'adaptive, voltage limit': lambda: systems.adaptive_loop(
        monitor=False, gains={'u_max': 20.0}),
    'pid': systems.pid_loop,
    'pid, ideal current': lambda: systems.pid_loop(ideal_current=True),
    "user's P controller": lambda: systems.closed_loop(user_p_controller()),
}


@pytest.mark.parametrize('name', list(LOOPS))
def test_compiled_runs_equal_python_control(name):
    loop = LOOPS[name]()
    params = {'a2': 1.3 * systems.NOMINAL_PLANT['a2']}
    result = run(loop, params)
    assert result.status == 'done'
    np.testing.assert_array_equal(result.times, TIMEPTS)
    reference = ct.input_output_response(
        loop, TIMEPTS, V, x0_of(loop), params=params,
        solve_ivp_method='LSODA', solve_ivp_kwargs=TOLERANCES)
    assert scaled_difference(reference.x, result.states) <= 1e-6
    assert scaled_difference(reference.y, result.outputs) <= 1e-6


def test_new_values_never_recompile():
    """Parameters, grids, set-points, states and Gamma's form are data."""
    loop = systems.adaptive_loop()
    kernel_loop = compiled.compile_kernels(loop)
    assert compiled.compile_kernels(loop) is kernel_loop
    other = systems.adaptive_loop(gains={'Gamma': np.diag([1.0, 2.0, 3.0]),
                                         'c1': 7.0})
    assert compiled.compile_kernels(other).module is kernel_loop.module
    timepts, v = systems.setpoint_steps([0.3, -0.2, 0.1], hold=0.5)
    result = run(loop, {'Gamma': 2.0}, timepts=timepts, v=v)
    assert result.status == 'done' and result.times.size == timepts.size


def test_a_continuous_loop_compiles_nothing_for_samples():
    # No sampled block: the sample callback's branch is pruned, so its
    # module compiles neither `discrete` nor `signals` (a second body as
    # large as the right-hand side's: seconds of a cold compile).
    module = compiled.compile_kernels(systems.adaptive_loop()).module
    assert module.NS == 0
    run(systems.adaptive_loop())
    assert module.discrete.signatures == []
    assert module.signals.signatures == []


def test_a_matrix_gain_is_nine_parameters_of_the_same_kernel():
    loop = systems.adaptive_loop(monitor=False)
    matrix = np.array([[2.0, 0.3, 0.0], [0.3, 1.0, 0.1], [0.0, 0.1, 3.0]])
    packed = compiled.compile_kernels(loop).packed({'Gamma': matrix})
    law = blocks.declaration(loop.syslist[2])
    assert law.kernel_params[6] == 'Gamma'
    start = compiled.compile_kernels(loop).plan.offsets[2] + 6
    np.testing.assert_array_equal(packed[start:start + 9], matrix.ravel())


def test_a_kernel_defined_in_a_function_compiles_without_the_cache():
    # Not importable by name (a closure), so the generated module gets it
    # injected; the answer is the same.
    def output(t, yr, theta, K):
        return (K * (yr - theta),)

    local = blocks.Block(blocks.Kernel(params=('K',), output=output),
                         inputs=['yr', 'theta'], outputs=['i_ref'],
                         params={'K': 8.0}, name='p_controller')
    importable = run(systems.closed_loop(user_p_controller()))
    injected = run(systems.closed_loop(local))
    np.testing.assert_array_equal(injected.states, importable.states)


def test_a_block_without_kernel_is_refused_by_name():
    sensor = blocks.angle_sensor(noise_std=1e-3)
    loop = systems.pid_loop(sensor=sensor)
    with pytest.raises(systems.errors.RouteNotApplicableError,
                       match="'angle_sensor'"):
        compiled.compile_kernels(loop)


def test_a_state_past_its_bound_stops_the_run_there():
    loop = systems.pid_loop()
    bounds = np.full(loop.nstates, 1e9)
    theta = loop.state_labels.index('arm_theta')
    bounds[theta] = 0.8
    result = run(loop, bounds=bounds)
    assert result.status == 'diverged' and result.state == theta
    # Reported at the first step past the bound: the states up to there
    # are the ones of the full run.
    full = run(loop)
    k = result.times.size
    assert 0 < k < TIMEPTS.size
    np.testing.assert_array_equal(result.states, full.states[:, :k])
    assert np.all(np.abs(full.states[theta, :k]) <= 0.8)
    assert result.t >= result.times[-1]


def test_the_wrong_sign_of_b0_diverges_within_the_bounds_check():
    loop = systems.adaptive_loop(gains={'sign_b0': -1.0})
    x0 = x0_of(loop)
    bounds = np.full(loop.nstates, 1e9)
    bounds[loop.state_labels.index('motor_i')] = 1e3
    bounds[loop.state_labels.index('arm_theta')] = 100.0
    # simulate's budget: on odeint's route (no step hook) LSODA grinds on
    # past the bound until an output interval takes the budget's steps
    # (60 s at this file's BUDGET of 1e7).
    budget = systems.simulation.guard.default_step_budget(TIMEPTS[0],
                                                          TIMEPTS[-1])
    kernel_loop = routes.compiled_runner(loop)
    result = kernel_loop.run(TIMEPTS, np.reshape(V, (1, -1)), x0,
                             kernel_loop.packed(), bounds=bounds,
                             budget=budget, **TOLERANCES)
    assert result.status == 'diverged'
    assert loop.state_labels[result.state] in ('motor_i', 'arm_theta')
    assert result.t < TIMEPTS[-1]


@needs_cvode
def test_a_step_budget_stops_the_run():
    loop = systems.pid_loop()
    kernel_loop = routes.compiled_runner(loop)
    result = kernel_loop.run(TIMEPTS, V.reshape(1, -1), x0_of(loop),
                             kernel_loop.packed(), bounds=np.full(
                                 loop.nstates, 1e9),
                             budget=50, **TOLERANCES)
    assert result.status == 'stalled' and result.steps == 51


# -- the path simulate takes ------------------------------------------------

@needs_cvode
def test_simulate_takes_the_compiled_path_by_default():
    loop = systems.adaptive_loop()
    route = choose(loop)
    assert (route.path, route.method) == ('compiled', 'CVODE')
    resp = systems.simulate(loop, TIMEPTS, V, estimates=HALF)
    reference = ct.input_output_response(
        loop, TIMEPTS, V, systems.initial_state(loop, HALF),
        solve_ivp_method='LSODA', solve_ivp_kwargs=TOLERANCES)
    assert resp.output_labels == reference.output_labels
    assert resp.state_labels == reference.state_labels
    assert scaled_difference(reference.y, resp.y) <= 1e-6


def test_a_solve_ivp_method_runs_the_numpy_path_with_it():
    loop = systems.pid_loop()
    route = choose(loop, 'LSODA')
    assert (route.path, route.method) == ('numpy', 'LSODA')
    assert choose(loop, path='numpy').method == 'LSODA'
    assert choose(loop, path='python-control').path == \
        'python-control'


@needs_cvode
def test_a_loop_with_a_block_without_kernel_runs_on_the_numpy_path():
    loop = systems.pid_loop(sensor=blocks.angle_sensor(noise_std=1e-3))
    assert choose(loop).path == 'numpy'
    with pytest.raises(ValueError, match="'angle_sensor' has no kernel"):
        choose(loop, path='compiled')
    with pytest.raises(ValueError, match="'angle_sensor' has no kernel"):
        choose(loop, 'CVODE')


@pytest.mark.parametrize('method, path', [('CVODE', 'numpy'),
                                          ('CVODE', 'python-control'),
                                          ('LSODA', 'compiled')])
def test_a_solver_off_its_path_is_refused(method, path):
    with pytest.raises(ValueError, match='CVODE'):
        choose(systems.pid_loop(), method, path)


def test_solve_ivp_options_cvode_lacks_are_refused_by_name():
    with pytest.raises(ValueError, match=r"\['events'\].*solve_ivp_method"):
        systems.simulate(systems.pid_loop(), TIMEPTS, V,
                         solve_ivp_kwargs={'events': lambda t, x: 1.0})
    with pytest.raises(ValueError, match="'atol'"):
        systems.simulate(systems.pid_loop(), TIMEPTS, V,
                         solve_ivp_kwargs={'atol': [1e-8] * 5})
    # The same options are fine on the numpy path.
    systems.simulate(systems.pid_loop(), TIMEPTS, V, solve_ivp_method='RK45',
                     solve_ivp_kwargs={'max_step': 0.01})


def test_max_step_bounds_cvode_steps():
    loop = systems.pid_loop()
    free = run(loop)
    kernel_loop = routes.compiled_runner(loop)
    bounded = kernel_loop.run(TIMEPTS, V.reshape(1, -1), x0_of(loop),
                              kernel_loop.packed(), bounds=np.full(
                                  loop.nstates, 1e9), budget=BUDGET,
                              max_step=1e-3, **TOLERANCES)
    assert bounded.steps >= TIMEPTS[-1] / 1e-3 > free.steps
    assert scaled_difference(free.states, bounded.states) <= 1e-6


def test_the_environment_switches_the_compiled_path_off(monkeypatch):
    monkeypatch.setenv(compiled.ENVIRONMENT, '0')
    assert 'switched off' in compiled.unavailable()
    assert choose(systems.adaptive_loop()).path == 'numpy'
    with pytest.raises(ValueError, match='switched off'):
        choose(systems.adaptive_loop(), path='compiled')


# -- compiled code cannot raise: what is not finite is refused, not used ------

def _inverse(t, yr, theta, K):
    return (K / (yr - theta),)          # divides by zero where theta = yr


def _root(t, yr, theta, K):
    return (K * np.sqrt(1.0 - t) * (yr - theta),)     # NaN after t = 1


@pytest.mark.filterwarnings('ignore:invalid value encountered in sqrt')
@pytest.mark.parametrize('output', [_inverse, _root])
def test_a_kernel_that_gives_no_number_fails_the_run_by_name(output):
    """Compiled code divides by zero as numpy does (inf); a derivative
    that is not finite is refused to CVODE, and the run fails saying so,
    where python-control's path raises the block's own error or stops at
    the non-finite state."""
    block = blocks.Block(blocks.Kernel(params=('K',), output=output),
                         inputs=['yr', 'theta'], outputs=['i_ref'],
                         params={'K': 0.5}, name='broken')
    loop = systems.closed_loop(block)
    timepts, v = systems.setpoint_steps([0.0, 0.4], hold=1.0)
    with pytest.raises(systems.SimulationError, match='not finite') as info:
        systems.simulate(loop, timepts, v)
    assert "'closed_loop'" in str(info.value)
    with pytest.raises((ArithmeticError, systems.SimulationError)):
        systems.simulate(loop, timepts, v, solve_ivp_method='LSODA')
