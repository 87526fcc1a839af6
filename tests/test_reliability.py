"""Runs that go wrong fail fast and clearly; long runs complete; the same
inputs give the same outputs.

Step counts, never seconds: the guard counts the solver's steps
(`DivergenceError.steps`), and `counted` records ``(t, steps)`` after
every step of a run.  Run ``pytest -s`` to see them.
"""

import pickle
import warnings

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import blocks
import systems
from systems import (
    AlgebraicLoopError,
    DivergenceError,
    SimulationError,
    simulate,
)
from systems.simulation import guard
from systems.simulation.routes import choose

TIMEPTS = np.linspace(0, 1, 201)
EVIDENCE = guard.STALL_EVIDENCE


class _Counting(guard.DivergenceGuard):
    """The guard, recording (t, steps) after every step it lets pass."""

    runs = []

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.record = []
        _Counting.runs.append(self)

    def fresh(self):
        """Each attempt's guard, recorded as a run of its own."""
        guard = super().fresh()
        guard.record = []
        _Counting.runs.append(guard)
        return guard

    def __call__(self, t, x):
        super().__call__(t, x)
        self.record.append((t, self.steps))


@pytest.fixture
def counted(monkeypatch):
    """The guards of the runs in a test, each with its (t, steps) record."""
    _Counting.runs = []
    monkeypatch.setattr(systems.simulation.arguments, 'DivergenceGuard',
                        _Counting)
    return _Counting.runs


def peak_pace(record, t0=0.0):
    """Largest average pace (steps per simulated second) the rule judged."""
    return max((n / (t - t0) for t, n in record if n >= EVIDENCE),
               default=0.0)


# -- divergent runs are stopped, by bound or by the stall rule ----------------

def test_wrong_sign_of_b0_is_reported_as_divergence():
    """Told the wrong sign, the law pushes the arm away: it must not hang.

    Measured: at t = 0.22 s of simulated time, after 483 steps, when the
    armature current passes 1 kA (before the guard, LSODA ground on for
    minutes).
    """
    with pytest.raises(DivergenceError) as info:
        simulate(systems.adaptive_loop(), np.linspace(0, 5, 1001), 1.0,
                 params={'sign_b0': -1.0}, estimates={'b0': -15.6})
    error = info.value
    print(f"wrong sign of b0: stopped at t = {error.time:.3g} s after "
          f"{error.steps} steps")
    assert 'diverged at t = ' in str(error) and 'motor_i' in str(error)
    assert any('sign_b0' in cause for cause in error.causes)
    assert 'sign_b0' in str(error)
    assert error.steps < 1000 and error.time < 0.5
    assert isinstance(error, RuntimeError)


#: The guard judges every solver step on the default route, except on
#: odeint's (SUNDIALS hidden or missing), which has no step hook: there it
#: judges the states at the output points, so a stall or a divergence is
#: reported at the first output point where it shows (docs/compiled.md,
#: "Two routes: CVODE and odeint"), with the steps LSODA took by then.
def judges_each_step(loop):
    """Whether `simulate`'s default route for `loop` checks every step."""
    return choose(loop, warn=False).method != 'odeint'


def test_estimates_far_off_are_stopped_early():
    """Measured: on CVODE (or numpy's LSODA) 'motor_i' leaves its bound
    within a few hundred steps; on odeint's route LSODA takes 10,000
    steps in the first 0.04 s, no state past its bound at an output
    point, and the stall rule stops it at the output point it fires.
    """
    loop = systems.adaptive_loop()
    timepts = np.linspace(0, 5, 1001)
    with pytest.raises(DivergenceError) as info:
        simulate(loop, timepts, 1.0,
                 estimates={'b0': 0.05, 'a2': 500.0, 'a1': 50.0})
    error = info.value
    print(f"estimates far off: {error.steps} steps, t = {error.time:.3g} s")
    assert error.time < 0.5
    if judges_each_step(loop):
        assert 'diverged' in str(error) and error.steps < 1000
    else:
        assert error.time in timepts
        assert 'diverged' in str(error) or (
            'stalled' in str(error) and error.steps >= EVIDENCE)


def test_state_bounds_can_be_tightened_by_label():
    with pytest.raises(DivergenceError, match="'arm_theta' reached"):
        simulate(systems.pid_loop(), TIMEPTS, 1.0,
                 state_bounds={'arm_theta': 0.5})
    with pytest.raises(systems.UnknownNameError, match="'theta'"):
        simulate(systems.pid_loop(), TIMEPTS, 1.0,
                 state_bounds={'theta': 0.5})


#: Found by hypothesis (before the guard it took minutes for 0.3 s).
WILD = {'lam1': 324.4, 'k2': 0.333, 'kp': 363.0, 'b0': 1.0, 'c1': 273.9,
        'u_max': 33.6, 'd1': 465.9, 'a2': 195.9, 'gamma_p': 172.9,
        'c2': 206.3, 'a1': 7.85, 'Gamma': 50.8, 'k1': 0.05, 'Ti': 20.2,
        'lam2': 379.0}


@pytest.mark.parametrize('case, loop, span, params, tolerances', [
    # Steps collapse from 6 us to 0.2 us (pace 192,000/s at step 10,000,
    # 800,000/s by step 60,000).
    ('absurd gains', systems.adaptive_loop(monitor=False), 0.3, WILD,
     {'rtol': 1e-6, 'atol': 1e-8}),
    # A 16 kHz mode of the PI loop forces 5 us steps: 1.6e6 steps/s at
    # step 10,000 with the adaptive law, 244,000 with the PID.
    ('tiny Ti', systems.adaptive_loop(), 5.0, {'Ti': 1e-7}, None),
    ('tiny Ti, PID', systems.pid_loop(), 5.0, {'Ti': 1e-7}, None),
])
def test_stuck_runs_stop_at_the_first_step_the_pace_is_judged(
        case, loop, span, params, tolerances):
    """On odeint's route: at the first output point the pace is judged
    (measured: 12,400, 38,300 and 12,000 steps, at 0.054, 0.05, 0.05 s)."""
    timepts = np.linspace(0, span, 101)
    with pytest.raises(DivergenceError, match='stalled') as info:
        simulate(loop, timepts, 1.0, params=params,
                 solve_ivp_kwargs=tolerances)
    error = info.value
    pace = error.steps / error.time
    print(f"{case}: stopped after {error.steps} steps at t = "
          f"{error.time:.3g} s, {pace:.3g} steps per simulated second")
    if judges_each_step(loop):
        assert error.steps == EVIDENCE
    else:
        assert error.time in timepts and error.steps >= EVIDENCE
    assert pace > guard.STEPS_PER_SECOND
    assert 'raise step_budget' in str(error)


# -- long legitimate runs complete --------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize('ideal_current', [True, False])
@pytest.mark.parametrize('method', [None, 'LSODA'],
                         ids=['compiled CVODE', 'numpy LSODA'])
def test_a_long_run_on_a_rich_reference_completes(counted, ideal_current,
                                                  method):
    """Issue 10, item 7: 100 s of ``1 + 0.8 sin(0.7 t) + 0.5 sin(2.3 t)``.

    The old rule (500-step windows extrapolated over the span, 200,000
    steps) stopped it as stalled at t = 1.5 s (0.64 s with the real
    current loop).  Measured with LSODA: 69,000 steps with an ideal
    current, 214,000 with the current loop; average paces at most 700 and
    2,200 steps per simulated second, against the rule's 100,000.  The
    compiled path's CVODE judges its steps by the same rule
    (`guard.stall_code`) after each of them; its guard reports the steps
    it took.
    """
    t = np.arange(0, 100 + 1e-9, 0.02)
    v = 1 + 0.8 * np.sin(0.7 * t) + 0.5 * np.sin(2.3 * t)
    resp = simulate(systems.adaptive_loop(ideal_current, monitor=False), t,
                    v, solve_ivp_method=method)
    run = counted[-1]
    steps = run.steps
    # The numpy path's guard sees every step; the compiled path's driver
    # checks them in compiled code and hands over the count: its average
    # pace over the run.
    pace = peak_pace(run.record) if run.record else steps / t[-1]
    print(f"ideal current {ideal_current}, {method or 'CVODE'}: {steps} "
          f"steps, peak average pace {pace:.3g} steps/s")
    assert steps > 2 * EVIDENCE           # long indeed: the rule judged it
    assert pace < guard.STEPS_PER_SECOND / 10
    error = np.abs(resp.outputs['theta'] - resp.outputs['yr'])
    assert np.max(error) < 0.03            # and it tracks


def test_a_quantized_encoder_run_completes(counted):
    """Chatter at the quantization steps costs many steps, legitimately.

    12-bit encoder, PID loop, 2 s (one move): measured 47,000 steps per
    simulated second at most, the largest pace of any legitimate run.
    """
    sensor = blocks.angle_sensor(quantization=2 * np.pi / 4096)
    resp = simulate(systems.pid_loop(sensor=sensor),
                    np.linspace(0, 2, 401), 1.0)
    run = counted[-1]
    print(f"quantized encoder: {run.steps} steps, peak average pace "
          f"{peak_pace(run.record):.3g} steps/s")
    assert run.steps > EVIDENCE
    assert peak_pace(run.record) < guard.STEPS_PER_SECOND
    assert resp.outputs['theta'][-1] == pytest.approx(1.0, abs=0.01)


# -- the rule itself, on step sequences ---------------------------------------

def _feed(check, times, x):
    """Steps at `times` into `check`; the steps taken when it stops."""
    check(0.0, x)
    for t in times:
        check(t, x)
    return check.steps


def test_the_average_pace_amortizes_a_transient_the_window_did_not():
    """50 s at 1,000 steps/s, then 100,000 steps within 0.1 s (a burst at
    10^6 steps/s): the average pace, 3,000/s, is far within the budget."""
    loop = systems.pid_loop()
    check = guard.DivergenceGuard(loop, 0.0, 100.0, {})
    quiet = np.arange(1, 50_001) * 1e-3
    burst = 50.0 + np.arange(1, 100_001) * 1e-6
    calm = 50.1 + np.arange(1, 49_901) * 1e-3
    steps = _feed(check, np.concatenate([quiet, burst, calm]),
                  np.zeros(loop.nstates))
    assert steps == 199_900
    assert check.budget == 100 * guard.STEPS_PER_SECOND


@pytest.mark.parametrize('pace, stopped_at', [
    (1.001 * guard.STEPS_PER_SECOND, EVIDENCE),
    (0.999 * guard.STEPS_PER_SECOND, None)])
def test_a_steady_pace_past_the_budgets_is_stopped_when_first_judged(
        pace, stopped_at):
    loop = systems.pid_loop()
    span = 1.0
    check = guard.DivergenceGuard(loop, 0.0, span, {})
    times = np.arange(1, int(pace * span) + 1) / pace
    x = np.zeros(loop.nstates)
    if stopped_at is None:
        assert _feed(check, times, x) == times.size
        return
    with pytest.raises(DivergenceError, match='average pace') as info:
        _feed(check, times, x)
    assert info.value.steps == stopped_at


@pytest.mark.parametrize('method', [None, 'LSODA'],
                         ids=['compiled CVODE', 'numpy LSODA'])
def test_step_budget_is_the_most_steps_a_run_takes(counted, method):
    """A run that takes N steps completes with a budget of N, not N - 1."""
    simulate(systems.pid_loop(), TIMEPTS, 1.0, solve_ivp_method=method)
    steps = counted[-1].steps
    simulate(systems.pid_loop(), TIMEPTS, 1.0, step_budget=steps,
             solve_ivp_method=method)
    assert counted[-1].steps == steps
    with pytest.raises(DivergenceError, match='past the step budget') \
            as info:
        simulate(systems.pid_loop(), TIMEPTS, 1.0, step_budget=steps - 1,
                 solve_ivp_method=method)
    assert info.value.steps == steps


@pytest.mark.parametrize('budget, error', [
    ('x', TypeError), (-1, ValueError), (0, ValueError), (1.5, TypeError),
    (True, TypeError), (float('inf'), TypeError)])
def test_step_budget_must_be_a_positive_integer(budget, error):
    with pytest.raises(error, match='step_budget must be a positive '
                                    'integer'):
        simulate(systems.pid_loop(), TIMEPTS, 1.0, step_budget=budget)


# -- errors name the loop's own causes, by type -------------------------------

def test_a_pid_loop_divergence_names_the_pid_not_the_adaptive_law():
    with pytest.raises(DivergenceError) as info:
        simulate(systems.pid_loop(), TIMEPTS, 1.0,
                 state_bounds={'arm_theta': 0.5})
    message = str(info.value)
    assert 'pid_kp' in message and 'given in state_bounds' in message
    assert 'sign_b0' not in message and 'estimates' not in message


def _chatter(t, x, u, params):
    return [-1e3 * np.sign(x[0] - 0.3 * u[0])]


@pytest.mark.parametrize('path', ['auto', 'python-control'])
def test_a_solver_failure_raises_with_the_solvers_message(path):
    """A discontinuous right-hand side that LSODA gives up on.

    python-control raises a plain RuntimeError for a solver failure and an
    algebraic loop alike; this loop has no feedthrough cycle, so it is a
    solver failure, not an `AlgebraicLoopError`.
    """
    chatter = ct.nlsys(_chatter, lambda t, x, u, p: [x[0]], inputs=['yr'],
                       outputs=['i_ref'], states=['x'], name='chatter')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        with pytest.raises(SimulationError, match='solve_ivp failed: ') \
                as info:
            simulate(systems.closed_loop(chatter), TIMEPTS, 1.0,
                     path=path)
    assert not isinstance(info.value, AlgebraicLoopError | DivergenceError)
    assert "block 'chatter'" in str(info.value)    # its own equations


def _algebraic_loop():
    """y = z + v + 1 and z = y: no signal values satisfy both."""
    ahead = ct.nlsys(None, lambda t, x, u, p: [u[0] + u[1] + 1.0],
                     inputs=['z', 'v'], outputs=['y'], name='ahead')
    echo = ct.nlsys(None, lambda t, x, u, p: [u[0]], inputs=['y'],
                    outputs=['z'], name='echo')
    lag = ct.nlsys(lambda t, x, u, p: [u[0] - x[0]], None, inputs=['y'],
                   outputs=['w'], states=['w'], name='lag')
    return ct.interconnect([ahead, echo, lag], inputs=['v'], outputs=['w'],
                           name='cycle')


@pytest.mark.parametrize('path', ['auto', 'python-control'])
def test_an_algebraic_loop_is_reported_naming_its_blocks(path):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        with pytest.raises(AlgebraicLoopError) as info:
            simulate(_algebraic_loop(), TIMEPTS, 0.0,
                     path=path)
    assert sorted(info.value.blocks) == ['ahead', 'echo']
    assert "'ahead'" in str(info.value) and "'echo'" in str(info.value)


@pytest.mark.parametrize('path, message', [
    ('auto', "output 'garbage' of 'closed_loop' is not finite at t = "),
    # One NaN contaminates every signal of python-control's output sweep.
    ('python-control', 'non-finite')])
def test_a_non_finite_output_is_never_returned(path, message):
    """An observer block whose output turns NaN: the run is refused."""
    broken = ct.nlsys(None, lambda t, x, u, p: [np.nan if t > 0.5 else 0.0],
                      inputs=['theta'], outputs=['garbage'], name='broken')
    loop = systems.closed_loop(
        blocks.pid_position_controller(**systems.pid_gains()),
        extra_blocks=[broken], outputs=['garbage'])
    with pytest.raises(SimulationError, match=message) as info:
        simulate(loop, TIMEPTS, 1.0, path=path)
    assert "block 'broken'" in str(info.value)


def test_errors_keep_their_attributes_through_pickling():
    """A sweep's workers hand their failures back pickled."""
    errors = [
        DivergenceError('stalled', causes=('a', 'b'), time=0.5, steps=7),
        AlgebraicLoopError('no values', ['ahead', 'echo'], causes=('c',)),
        systems.FeedthroughError('reads its input', 'sensor'),
        systems.UnknownNameError('parameter', ['kp_pid'], ['pid_kp'])]
    for error in errors:
        again = pickle.loads(pickle.dumps(error))
        assert type(again) is type(error) and str(again) == str(error)
        assert vars(again) == vars(error)


def test_the_same_inputs_give_identical_outputs():
    sensor = blocks.angle_sensor(noise_std=2e-3, bandwidth=20.0, seed=7,
                                 duration=2.0)
    loop = systems.adaptive_loop(sensor=sensor)
    first = simulate(loop, TIMEPTS, 1.0, params={'kp': 30.0})
    again = simulate(loop, TIMEPTS, 1.0, params={'kp': 30.0})
    np.testing.assert_array_equal(np.asarray(first.outputs),
                                  np.asarray(again.outputs))
    rebuilt = systems.adaptive_loop(sensor=blocks.angle_sensor(
        noise_std=2e-3, bandwidth=20.0, seed=7, duration=2.0))
    np.testing.assert_array_equal(
        np.asarray(simulate(rebuilt, TIMEPTS, 1.0,
                            params={'kp': 30.0}).outputs),
        np.asarray(first.outputs))


# Property-based: random parameter sets, valid and invalid.
POSITIVE = ('c1', 'c2', 'k1', 'k2', 'd1', 'gamma_p', 'lam1', 'lam2', 'kp',
            'Ti')
SHORT = np.linspace(0, 0.3, 61)
LOOP = systems.adaptive_loop(monitor=False)

valid_sets = st.fixed_dictionaries({}, optional={
    **{name: st.floats(0.05, 500.0) for name in POSITIVE},
    'Gamma': st.floats(0.01, 100.0),
    'sign_b0': st.sampled_from([1.0, -1.0]),
    'a1': st.floats(0.0, 20.0), 'a2': st.floats(0.0, 200.0),
    'b0': st.floats(1.0, 100.0) | st.floats(-100.0, -1.0),
    'u_max': st.floats(1.0, 100.0),
})

invalid_values = st.one_of(
    st.tuples(st.sampled_from(POSITIVE),
              st.floats(-100.0, 0.0) | st.just(float('nan'))
              | st.just(float('inf'))),
    st.tuples(st.just('sign_b0'), st.floats(-0.99, 0.99)),
    st.tuples(st.just('b0'), st.just(0.0)),
    st.tuples(st.just('Gamma'), st.floats(-10.0, 0.0)),
)


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(valid_sets)
def test_a_valid_set_simulates_finitely_or_reports_divergence(params):
    try:
        resp = simulate(LOOP, SHORT, 1.0, params=params,
                        solve_ivp_kwargs={'rtol': 1e-6, 'atol': 1e-8})
    except DivergenceError as error:     # a clear failure, never a hang
        budget = guard.default_step_budget(0.0, SHORT[-1])
        # odeint's route judges the budget at the output points: at most
        # one interval late, whose steps LSODA caps at budget + 1.
        late = 0 if judges_each_step(LOOP) else budget
        assert error.steps <= budget + 1 + late
        return
    except SimulationError:
        return
    assert np.all(np.isfinite(np.asarray(resp.outputs)))


@settings(max_examples=25, deadline=None, derandomize=True)
@given(valid_sets, invalid_values)
def test_an_invalid_set_raises_naming_a_bad_key(params, bad):
    key, value = bad
    with pytest.raises((ValueError, TypeError)) as info:
        simulate(LOOP, SHORT, 1.0, params={**params, key: value})
    assert f"'{key}'" in str(info.value)


@pytest.mark.parametrize('path', ['auto', 'python-control'])
def test_a_block_that_reads_inputs_it_declares_it_does_not_is_refused(
        path):
    """Probed once at the start of the run, on either path."""
    liar = blocks.Block(None, None, lambda t, x, u, p: [u[0]],
                        inputs=['theta'], outputs=['theta_meas'],
                        feedthrough=False, name='liar')
    with pytest.raises(systems.FeedthroughError) as info:
        simulate(systems.pid_loop(sensor=liar), TIMEPTS, 1.0,
                 path=path)
    assert info.value.block == 'liar'
