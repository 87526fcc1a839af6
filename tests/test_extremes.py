"""Margins at the solver's own steps (issue 28, item 1).

With ``resolve_extremes`` the CVODE route reports a run at every step
it accepts, with the signals' slopes there; the requirements take their
margins with the peaks of the cubics between the steps
(`systems.requirements.extremes`).  What follows from that:

* a grid sees no peak that the steps miss: every grid's margin is at
  least the steps' margin (to the solver's tolerance), and refining the
  grid (5 ms, 0.5 ms, 0.05 ms) brings its margin down towards the steps'
  one;
* the slopes are the signals' derivatives: the slope of ``theta`` is
  ``omega``, that of ``yr`` is ``yr_dot`` (the loops output both);
* the routes that do not report their steps refine the time points to
  the resolution instead, with every restart instant.

Solver: CVODE (BDF) at the default tolerances (rtol 1e-8, atol 1e-10).
"""

import numpy as np
import pytest

import blocks
import systems
from systems.loops.signals import slopes_of
from systems.requirements import (
    above,
    always,
    below,
    eventually,
    peak,
    within,
)
from systems.requirements.drive import drive_requirements
from systems.requirements.extremes import critical_points, with_extremes
from systems.requirements.kinds import Margins, MoveRequirement
from systems.requirements.verification import margin_grid, restarts
from systems.simulation.arguments import CheckedRun
from systems.simulation.grids import RESOLUTION, refine
from systems.simulation.options import SimulationOptions
from systems.simulation.routes import choice
from systems.sweeps.fingerprint import loop_fingerprint, run_keys

T, V = systems.setpoint_steps((0.5, 2.5, -1.0), 3.0)

REQUIREMENTS = {**drive_requirements(), 'current <= 16.2 A': peak('i', 16.2)}

GRIDS = (None, 0.5e-3, 0.05e-3)     # the 5 ms samples, then refined


def reports_steps(loop):
    return choice.choose(loop, None, 'auto', warn=False).route.reports_steps


def needs_cvode(loop):
    if not reports_steps(loop):
        pytest.skip("the CVODE route (which reports its steps) is not the "
                    "route here: the grid fallback is tested below")


LOOPS = {'adaptive': lambda: systems.adaptive_loop(monitor=False),
         'pid': systems.pid_loop}


def grids_against_steps(loop, requirements, params=None, setpoint=V):
    """By how much each grid of `GRIDS` gives a larger margin than the
    solver's steps, by requirement (in its unit), and the requirements'
    units."""
    measure = Margins(tuple(requirements.items()))
    at_steps = measure(systems.simulate(loop, T, setpoint, params=params,
                                        resolve_extremes=RESOLUTION))
    grids = {}
    for resolution in GRIDS:
        fine, v = refine(T, setpoint, resolution,
                         restarts([loop], T, setpoint))
        grids[resolution] = measure(systems.simulate(loop, fine, v,
                                                     params=params))
    return {(name, requirements[name].unit): [grids[r][name] - margin
                                              for r in GRIDS]
            for name, margin in at_steps.items()}


#: What a grid may find beyond the steps' cubics, by unit: the solver's
#: relative tolerance (1e-8) of the signals' sizes (2.5 rad, 30 A, 100 V;
#: the overshoot in % of a move of 0.5 rad or more).
SOLVER = {'rad': 1e-8 * 2.5, 'A': 1e-8 * 30, 'V': 1e-8 * 100,
          '%': 1e-8 * 2.5 * 100 / 0.5}


def assert_grids_converge_to_the_steps(seen):
    for (requirement, unit), more in seen.items():
        # No grid finds a peak the steps and their cubics miss (beyond the
        # solver's tolerance) ...
        assert min(more) >= -SOLVER[unit], (requirement, more)
        # ... and the finer the grid, the closer to the steps' margin:
        # the 0.05 ms grid at least 6 times closer than the 0.5 ms one
        # (a peak's top is missed by the square of the spacing, a value
        # still rising at a restart by the spacing).
        assert more[2] <= more[1] / 6 + SOLVER[unit], (requirement, more)


@pytest.mark.parametrize('name', LOOPS)
@pytest.mark.parametrize('params', [{}, {'a2': 131.0}],
                         ids=['nominal', 'payload x3'])
def test_every_grid_sees_no_more_than_the_steps_and_converges_to_them(
        name, params):
    loop = LOOPS[name]()
    needs_cvode(loop)
    seen = grids_against_steps(loop, REQUIREMENTS, params)
    assert_grids_converge_to_the_steps(seen)
    for requirement, more in seen.items():      # measured: 2e-6 at most
        assert more[2] <= 3e-6, (requirement, more)     # (in its unit)


def test_a_current_spike_between_the_samples_is_seen_without_a_grid():
    # The current's peak after a move lasts about a millisecond: on the
    # 5 ms samples alone it passes (27.9 A), at the solver's steps, with
    # no grid, it is seen as the 0.05 ms grid sees it (28.6 A).
    loop = systems.adaptive_loop(monitor=False)
    needs_cvode(loop)
    params = {'a2': 131.0}                   # three times the payload
    requirement = peak('i', 28.2)
    coarse = requirement.margin(systems.simulate(loop, T, V, params=params))
    resp = systems.simulate(loop, T, V, params=params,
                            resolve_extremes=RESOLUTION)
    fine, v = refine(T, V, 0.05e-3, restarts([loop], T, V))
    dense = requirement.margin(systems.simulate(loop, fine, v,
                                                params=params))
    assert coarse > 0 > dense
    # (the grid's own miss of the top: 2e-6 A)
    assert 0 <= dense - requirement.margin(resp) < 3e-6
    assert resp.time.size < refine(T, V, RESOLUTION)[0].size / 2


@pytest.mark.parametrize('name', LOOPS)
def test_the_steps_margins_do_not_depend_on_the_spacing_of_the_points(
        name):
    # CVODE steps as the plant needs, wherever the response is reported,
    # and the margins read the signals where the windows open (a move's
    # settling time, an `eventually` from 3.2071 s, an `always` over 1.8
    # ms): the 5 ms points, 1 ms points, 2.7 ms points or three points on
    # which no jump of the set-point falls give the same margins, to the
    # solver's tolerance (measured: 1e-10 at most; without the windows'
    # edges the `eventually` moves by 1e-3 rad from one grid to another).
    loop = LOOPS[name]()
    needs_cvode(loop)
    windows = {'theta soon below 2 rad': eventually(below('theta', 2.0),
                                                    3.2071, 3.3),
               'current in 1.8 ms': always(within('i', 30.0, unit='A'),
                                           3.0013, 3.0031)}
    requirements = {**REQUIREMENTS, **windows}
    measure = Margins(tuple(requirements.items()))
    # Three points only: the record of the steps grows from room for 12
    # rows to all of them (about 1,200).
    grids = (T, systems.setpoint_steps((0.5, 2.5, -1.0), 3.0, dt=1e-3)[0],
             np.linspace(T[0], T[-1], 3335), np.array([T[0], 4.5, T[-1]]))
    assert not np.isin(V.jumps(T[0], T[-1]), grids[2]).any()
    responses = [systems.simulate(loop, timepts, V,
                                  resolve_extremes=RESOLUTION)
                 for timepts in grids]
    assert responses[3].time.size > 50 * 12
    first, *others = (measure(resp) for resp in responses)
    for margins in others:
        for requirement, margin in margins.items():
            unit = requirements[requirement].unit
            assert abs(margin - first[requirement]) <= SOLVER[unit], \
                (requirement, margin, first[requirement])


def test_a_pulse_in_time_of_a_blocks_own_is_seen_on_the_grid_besides():
    # A block's output that is a 1 ms pulse in time of its own (a hat in
    # the current command, at 1.0025 s, in a calm stretch of the run) is
    # felt by no state the solver resolves, and CVODE's steps there are
    # longer than the pulse: at the steps alone the margin misses it.
    # The block's kernel reads its time, so the run is reported on the
    # grid of the resolution besides its steps, and the margin sees it.
    from systems.simulation.grids import steps_suffice
    from tests.test_verify import spiking_loop
    loop = spiking_loop()
    needs_cvode(loop)
    assert not steps_suffice(loop, True)
    assert steps_suffice(systems.adaptive_loop(), True)
    requirement = peak('i_ref', 20.0)
    resp = systems.simulate(loop, T, V, resolve_extremes=RESOLUTION)
    assert requirement.margin(resp) < -5
    assert slopes_of(resp) is not None          # the steps, and the grid
    assert np.max(np.diff(resp.time)) <= RESOLUTION * (1 + 1e-9)
    # At the steps alone (the solver's own output points): missed.
    t, signals = systems.loops.signals.signals_of(resp)
    steps = np.isin(t, T) | ~np.isin(t, refine(T, V, RESOLUTION)[0])
    assert np.max(np.diff(t[steps])[(t[steps][1:] > 0.99) &
                                    (t[steps][1:] < 1.02)]) > 1e-3
    assert requirement.margin_of(
        t[steps], {name: value[steps] for name, value in signals.items()}) > 0
    # A largest step (max_step) shorter than the pulse makes the solver
    # step through it.
    seen = systems.simulate(loop, T, V, resolve_extremes=RESOLUTION,
                            solve_ivp_kwargs={'max_step': 0.25e-3})
    assert requirement.margin(seen) < -5


def test_a_kernel_reads_its_time_or_is_taken_to():
    def constant(t, x, k):
        return (k * x,)

    def pulse(t, x, k):
        return (k * x * (t > 1.0),)

    def passes(t, x, k):
        return pulse(t, x, k)

    def rest(*arguments):
        return (arguments[1],)

    def kernel(output):
        return blocks.Kernel(params=('k',), output=output, update=constant)

    assert not kernel(constant).reads_time()
    for output in (pulse, passes, rest):
        assert kernel(output).reads_time(), output.__name__


def test_a_loop_whose_kernel_reads_time_keys_its_resolution():
    # Reported on the grid besides its steps, its result depends on the
    # resolution: its record's key holds it (sweep keys its runs so).
    from systems.simulation.grids import steps_suffice
    from tests.test_verify import spiking_loop
    options = SimulationOptions(resolve_extremes=RESOLUTION)
    for loop, held in ((spiking_loop(), RESOLUTION),
                       (systems.pid_loop(), ['solver steps', RESOLUTION])):
        run = CheckedRun(loop, T, V, None, options)
        assert run.settings(steps_suffice(loop, True))[
            'resolve_extremes'] == held


@pytest.mark.parametrize('name', LOOPS)
def test_the_slopes_are_the_derivatives(name):
    loop = LOOPS[name]()
    needs_cvode(loop)
    resp = systems.simulate(loop, T, V, resolve_extremes=RESOLUTION)
    slopes = slopes_of(resp)
    assert set(slopes.slopes) == {*resp.output_labels, 'v'}
    for signal, derivative in (('theta', 'omega'), ('yr', 'yr_dot'),
                               ('yr_dot', 'yr_ddot')):
        expected = resp.outputs[derivative]
        assert np.allclose(slopes.slopes[signal], expected, rtol=1e-5,
                           atol=1e-5 * np.abs(expected).max())
    assert not np.any(slopes.slopes['v'])          # steps stand still
    # Just before each jump the set-point is still the former level.
    left = slopes.left
    assert np.array_equal(left.time, V.jumps(T[0], T[-1]))
    assert np.array_equal(left.values['v'], V.at(left.time - 1e-6))
    k = np.searchsorted(resp.time, left.time)
    assert np.allclose(left.values['theta'], resp.outputs['theta'][k],
                       rtol=0, atol=1e-9)          # the angle is continuous


def test_a_digital_loop_is_resolved_at_its_samples_too():
    # The voltage is largest just before a sample (it creeps up while the
    # command is held): the steps' margin takes the value there, which a
    # grid approaches as its spacing shrinks.
    loop = systems.pid_loop(digital=blocks.Digital(0.002))
    needs_cvode(loop)
    assert_grids_converge_to_the_steps(grids_against_steps(
        loop, {'voltage': peak('u', 24.0), 'current': peak('i', 10.0)}))


def test_a_set_point_given_as_samples_turns_at_the_ends_of_its_ramps():
    # Given as samples, the set-point ramps over one 5 ms interval at each
    # move: the slopes of the signals it drives turn there, and the cubic
    # of the interval before a ramp ends with the slopes just before it.
    loop = systems.pid_loop()
    needs_cvode(loop)
    samples = np.asarray(V)
    resp = systems.simulate(loop, T, samples, resolve_extremes=RESOLUTION)
    turns = slopes_of(resp).kinks.time
    assert turns.size == 2 * (V.jumps(T[0], T[-1]).size)    # two a ramp
    assert_grids_converge_to_the_steps(grids_against_steps(
        loop, REQUIREMENTS, setpoint=samples))


def test_the_slopes_just_before_a_restart_are_those_before_it():
    # A 1 ms sampled encoder restarts the run every millisecond; where a
    # restart falls where the set-point's ramp (given as samples) starts
    # or ends, the slope of yr_ddot (which v drives directly) just before
    # it is the one before the turn: the difference quotient of the value
    # 1 us earlier.
    import control as ct
    encoder = blocks.sampled(ct.ss([], [], [], [[1]], inputs=['theta'],
                                   outputs=['theta_meas'], name='encoder'),
                             1e-3)
    loop = systems.pid_loop(sensor=encoder)
    needs_cvode(loop)
    samples = np.asarray(V)
    left = slopes_of(systems.simulate(loop, T, samples,
                                      resolve_extremes=RESOLUTION)).left
    for instant in (2.995, 3.0, 3.005):
        j = np.argmin(np.abs(left.time - instant))
        earlier = left.time[j] - 1e-6
        probe = np.union1d(T, [earlier])
        before = systems.simulate(loop, probe, np.interp(probe, T, samples))
        value = before.outputs['yr_ddot'][np.searchsorted(probe, earlier)]
        quotient = (left.values['yr_ddot'][j] - value) / 1e-6
        assert left.slopes['yr_ddot'][j] == pytest.approx(
            quotient, rel=1e-4, abs=1e-3), instant


def test_hermite_critical_points():
    # p(s) = s^3 - s^2 on [0, 1]: p(0) = p(1) = 0, slopes 0 and 1; its
    # only critical point inside is s = 2/3.
    which, s = critical_points(*(np.array([x]) for x in (0.0, 0.0, 0.0,
                                                            1.0)))
    assert which.tolist() == [0] and np.isclose(s[0], 2 / 3)
    # A line has none; nor has a cubic whose peak lies outside.
    assert critical_points(*(np.array([x]) for x in (0.0, 1.0, 1.0,
                                                     1.0)))[0].size == 0
    assert critical_points(*(np.array([x]) for x in (0.0, 1.0, 2.0,
                                                     2.0)))[0].size == 0


def test_with_extremes_finds_a_peak_between_two_points():
    from systems.loops.signals import LeftLimits, Signals, Slopes
    t = np.array([0.0, 1.0])
    x = Signals({'x': np.array([0.0, 0.0])})     # sin(pi t) at 0 and 1
    none = LeftLimits(np.zeros(0), {}, {})
    slopes = Slopes({'x': np.array([np.pi, -np.pi])}, none, none)
    t2, x2 = with_extremes(t, x, slopes, {'x'})
    assert t2.size == 3 and np.isclose(t2[1], 0.5)
    assert np.isclose(x2['x'][1], np.pi / 4)    # the cubic's top


def test_an_interval_that_ends_at_a_jump_with_no_left_limit_is_not_searched():
    # x = sin(pi t) on [0, 1] and [1, 2]; an input jumps at 1 s but the
    # response holds no value before it (no left limit): the first cubic
    # would join the two sides of the jump, so only the second interval
    # is searched.
    from systems.loops.signals import LeftLimits, Signals, Slopes
    t = np.array([0.0, 1.0, 2.0])
    x = Signals({'x': np.zeros(3)}, jumps={'v': [1.0]})
    none = LeftLimits(np.zeros(0), {}, {})
    slopes = Slopes({'x': np.array([np.pi, -np.pi, np.pi])}, none, none)
    t2, _ = with_extremes(t, x, slopes, {'x'})
    assert np.allclose(t2, [0.0, 1.0, 1.5, 2.0])
    # With the value and slope before the jump known, both are searched,
    # and a point just before the jump holds the value there.
    left = LeftLimits(np.array([1.0]), {'x': np.zeros(1)},
                      {'x': np.array([-np.pi])})
    t3, _ = with_extremes(t, x, Slopes(slopes.slopes, left, none), {'x'})
    assert t3.size == 6 and np.allclose(t3[[0, 1, 3, 4, 5]],
                                        [0.0, 0.5, 1.0, 1.5, 2.0])
    assert 1.0 - 1e-8 < t3[2] < 1.0


def test_the_kinds_say_whether_their_margin_is_found_at_the_peaks():
    from systems.requirements import Requirement, both, either
    from systems.requirements.drive import drive_requirements
    theta = within('theta', 0.01, of=1.0)
    declared = {**drive_requirements(), 'peak': peak('i', 10.0),
                'always both': always(both(below('i', 10.0),
                                           above('i', -10.0))),
                'eventually either': eventually(either(below('i', 1.0),
                                                       above('i', 5.0)))}
    assert all(r.found_at_peaks() for r in declared.values())
    # Where a signal crosses a level (the closest approach to 1 rad, the
    # least of two margins that cross), or nothing is declared: not.
    class Mine(Requirement):
        pass

    class MyMove(MoveRequirement):
        name = 'mine'

        def on_move(self, t, signals, k, move, span):
            return self.limit - np.abs(signals['theta'][span]) ** 0.5

    for requirement in (eventually(theta), always(within('i', 1.0, of='u')),
                        always(either(below('theta', 1.0),
                                      above('theta', 1.2))),
                        always(eventually(theta), 0.0, 1.0), Mine(),
                        MyMove(1.0)):
        assert not requirement.found_at_peaks(), requirement


def test_a_margin_not_found_at_the_peaks_reads_the_cubics_at_the_resolution():
    # The closest approach of the angle to 1 rad, as it passes on the way
    # to 2.5 rad: between two steps.  Read on the cubics at 0.5 ms it is
    # within a 0.5 ms grid's own error of the 0.05 ms grid's margin (the
    # angle's speed times half the spacing), below it as a sampled
    # maximum is.
    loop = systems.adaptive_loop(monitor=False)
    needs_cvode(loop)
    requirement = eventually(within('theta', 0.01, of=1.0))
    resp = systems.simulate(loop, T, V, resolve_extremes=RESOLUTION)
    assert slopes_of(resp).resolution == RESOLUTION
    fine, v = refine(T, V, 0.05e-3, restarts([loop], T, V))
    dense = systems.simulate(loop, fine, v)
    speed = np.max(np.abs(dense.outputs['omega']))
    missed = requirement.margin(dense) - requirement.margin(resp)
    assert -SOLVER['rad'] <= missed <= speed * RESOLUTION / 2
    # The steps alone would miss more than that here.
    t, signals = systems.loops.signals.signals_of(resp)
    t2, at_steps = with_extremes(t, signals, slopes_of(resp), {'theta'})
    assert requirement.margin(dense) - requirement.margin_of(
        t2, at_steps) > missed


def test_with_extremes_adds_a_point_at_each_edge_between_two_points():
    from systems.loops.signals import LeftLimits, Signals, Slopes
    t = np.array([0.0, 1.0, 2.0])
    x = Signals({'x': t.copy()})               # x = t: no peak inside
    none = LeftLimits(np.zeros(0), {}, {})
    slopes = Slopes({'x': np.ones(3)}, none, none)
    # An edge inside an interval gets a point; one at a point, or outside
    # the record, none.
    t2, x2 = with_extremes(t, x, slopes, {'x'}, [0.25, 1.0, 2.5, -1.0])
    assert t2.tolist() == [0.0, 0.25, 1.0, 2.0]
    assert np.allclose(x2['x'], t2)


def test_a_window_gives_its_edges_at_the_first_point():
    t = np.linspace(1.0, 2.0, 11)
    requirement = always(within('i', 10.0), 0.25, 0.5)
    assert sorted(requirement.edges(t, {})) == [1.25, 1.5]
    assert always(within('i', 10.0)).edges(t, {}).tolist() == [1.0]
    assert within('i', 10.0).edges(t, {}).size == 0


def test_the_other_routes_refine_the_points_instead():
    # A 2.3 ms digital PID (its samples fall between the 0.5 ms points),
    # one move and back, 1 s each (a sampled run restarts the numpy path's
    # solver at every sample: a few seconds a simulated second).
    loop = systems.pid_loop(digital=blocks.Digital(0.0023))
    t, v = systems.setpoint_steps((0.5, 0.0), 1.0)
    resp = systems.simulate(loop, t, v, path='numpy',
                            resolve_extremes=RESOLUTION)
    assert slopes_of(resp) is None
    assert np.max(np.diff(resp.time)) <= RESOLUTION * (1 + 1e-9)
    instants = restarts([loop], t, v)
    k = np.searchsorted(resp.time, instants)
    nearest = np.minimum(np.abs(resp.time[k] - instants),
                         np.abs(resp.time[k - 1] - instants))
    assert nearest.max() < 1e-9       # every sample and jump a point
    assert not np.all(np.isin(instants, refine(t, v, RESOLUTION)[0]))
    fine, _ = refine(t, v, RESOLUTION, instants)
    assert np.array_equal(resp.time, fine)


def test_a_key_holds_what_the_route_makes_of_the_resolution():
    loop = systems.pid_loop()
    run = CheckedRun(loop, T, V, None,
                     SimulationOptions(resolve_extremes=RESOLUTION))
    other = CheckedRun(loop, T, V, None,
                       SimulationOptions(resolve_extremes=2 * RESOLUTION))
    plain = CheckedRun(loop, T, V, None, SimulationOptions())
    # At the solver's steps the resolution is still the spacing at which
    # a margin not found at the peaks reads the cubics (at 0.5 ms and 2
    # ms, 0.00982 and 0.00947 for the closest approach of the angle to
    # 1 rad): the key holds it, and the steps ...
    fingerprint = loop_fingerprint(loop)
    keys = {run_keys(fingerprint, each.settings(steps), [{}])[0]
            for each in (run, other) for steps in (True, False)}
    assert len(keys) == 4
    assert run.settings(True)['resolve_extremes'] == ['solver steps',
                                                      RESOLUTION]
    # ... on a grid the resolution; without it, the key is as before.
    assert run.settings(False)['resolve_extremes'] == RESOLUTION
    assert 'resolve_extremes' not in plain.settings(False)


def test_a_run_on_other_points_keeps_its_span_and_guard():
    run = CheckedRun(systems.pid_loop(), T, V, None, SimulationOptions())
    fine = run.on(*refine(T, V, 1e-3))
    assert fine.timepts.size > T.size and fine.v.size == fine.timepts.size
    assert fine.x0 is run.x0 and fine.steps is run.steps
    assert fine.new_guard().budget == run.new_guard().budget
    with pytest.raises(ValueError, match='span'):
        run.on(T[:-1], V)


@pytest.mark.parametrize('value', [0, -1e-3, float('inf'), float('nan'),
                                   'fine', True])
def test_a_resolution_that_is_no_time_is_refused(value):
    with pytest.raises(ValueError, match='resolve_extremes'):
        SimulationOptions(resolve_extremes=value)


def test_verify_takes_its_resolution_once():
    options = SimulationOptions(resolve_extremes=RESOLUTION)
    with pytest.raises(TypeError, match='resolution='):
        margin_grid([systems.pid_loop()], T, V, RESOLUTION, options,
                    'verify')
    with pytest.raises(ValueError, match='resolution'):
        margin_grid([systems.pid_loop()], T, V, 0.0, SimulationOptions(),
                    'verify')
    timepts, v, resolved = margin_grid([systems.pid_loop()], T, V,
                                       RESOLUTION, SimulationOptions(),
                                       'verify')
    assert timepts is T and resolved.resolve_extremes == RESOLUTION


def test_a_change_at_a_jump_keeps_the_value_before_it():
    # A change that comes at a set-point's jump (a restart of the first
    # run already): the left limit there is the value before the jump,
    # and a change of nothing gives the run's own margins.
    loop = systems.pid_loop()
    needs_cvode(loop)
    measure = Margins(tuple(REQUIREMENTS.items()))
    alone = measure(systems.simulate(loop, T, V,
                                     resolve_extremes=RESOLUTION))
    changed = measure(systems.simulate_with_change(
        loop, T, V, 3.0, {}, resolve_extremes=RESOLUTION))
    for name, margin in alone.items():
        unit = REQUIREMENTS[name].unit
        assert abs(changed[name] - margin) <= SOLVER[unit] + 1e-6, name


def test_a_change_during_the_run_is_a_restart_of_the_steps():
    # simulate_with_change joins two runs: the change instant is where
    # the second restarts, the first run's last values its left limit.
    loop = systems.adaptive_loop(monitor=False)
    needs_cvode(loop)
    change, after = 4.0, {'a2': 131.0}
    resp = systems.simulate_with_change(loop, T, V, change, after,
                                        resolve_extremes=RESOLUTION)
    slopes = slopes_of(resp)
    assert change in slopes.left.time
    assert all(values.size == slopes.left.time.size
               for values in slopes.left.values.values())
    measure = Margins(tuple(drive_requirements().items()))
    fine, v = refine(T, V, 0.05e-3, restarts([loop], T, V))
    grid = measure(systems.simulate_with_change(loop, fine, V.on(fine),
                                                change, after))
    for name, margin in measure(resp).items():
        unit = REQUIREMENTS[name].unit
        assert grid[name] >= margin - SOLVER[unit], name
