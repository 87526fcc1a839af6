"""Parameter-variation suite: adaptive against PID over a plant grid.

The grid (21 variants of payload, friction and winding resistance), the
scenario (two passes over the operating range, see
`systems.studies.variation.REPEATED_MOVES`) and the measurements are those of
`systems.studies.variation`; ``python -m systems.studies.variation``
regenerates the table of docs/studies.md (docs/parameter_variation.md,
which that page includes).  The loops track the same reference
trajectory; the adaptive loop starts from the nominal model's estimates, the
PID keeps its nominal tuning.

The first part is a test suite on `systems.verify`: requirements with
signed margins (`systems.requirements`), those each loop meets on every
variant, and those it does not meet documented as known limits.  The
second compares the loops on the study's records.  Thresholds come from
the measured numbers quoted beside them (rtol 1e-6, atol 1e-8).
"""

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import systems
from systems.requirements import always, overshoot, peak, tracks, within
from systems.studies.variation import (
    REPEATED_HOLD,
    REPEATED_MOVES,
    STUDY_NAME,
    STUDY_TOLERANCES,
    pass_ratio,
    run_study,
    study_grid,
)

GRID = study_grid()
LABELS = [variant.label for variant in GRID]

#: The study and the report are computed once, in one worker (a
#: module-scoped fixture is computed in each worker that runs one of its
#: tests), and left out of CI's pass without the compiled path (84 runs
#: of 21 s each, twice, are minutes on the numpy path).
pytestmark = [pytest.mark.xdist_group('parameter_variation'),
              pytest.mark.many_runs]


@pytest.fixture(scope='module')
def study_records(tmp_path_factory):
    store = tmp_path_factory.mktemp('study') / 'study.db'
    with ProcessPoolExecutor(max_workers=2) as executor:
        records = run_study(executor=executor, store=store)
    assert all(record['ok'] for record in records), [
        record['error'] for record in records if not record['ok']]
    return store, records


@pytest.fixture(scope='module')
def study(study_records):
    by_loop = {'adaptive': {}, 'pid': {}, 'frozen': {}, 'pid_ff': {}}
    for record in study_records[1]:
        by_loop[record['loop']][record['label']] = record['metrics']
    return by_loop


def test_the_study_is_kept_in_its_store(study_records):
    store, records = study_records
    assert systems.load_records(store, study=STUDY_NAME) == records
    # A second call reads the finished study back from its store.
    assert run_study(store=store) == records


def test_the_grid_has_at_least_twenty_cases():
    assert len(GRID) >= 20 and len(set(LABELS)) == len(LABELS)


# -- requirements over the grid (systems.verify) ------------------------------

TIMEPTS, V = systems.setpoint_steps(REPEATED_MOVES, REPEATED_HOLD)
END = TIMEPTS[-1]

#: What a drive and the application ask, checked on every loop and variant;
#: margins on the 0.5 ms grid of `systems.verify`.
REQUIREMENTS = {
    # The design's guarantee: the error converges (the last 0.5 s).
    'converges to 2.5 mrad': always(within('theta', 2.5e-3, of='yr'),
                                    END - 0.5, END),
    # The last move (-1 -> 0.5 rad) settles within 2 % of its size in 2 s.
    'settles to 0.03 rad in 2 s': always(within('theta', 0.03, of='v'),
                                         END - 1.0, END),
    'error within 0.5 rad': tracks(0.5),
    'error within 0.75 rad': tracks(0.75),
    'current within 20 A': peak('i', 20.0),
    'overshoot within 5 %': overshoot(5.0),
    # Known limits (see the tests below): a 10 A, 24 V drive.
    'a 10 A drive': peak('i', 10.0),
    'a 24 V drive': peak('u', 24.0),
}

#: The requirements each loop meets on every variant (measured margins in
#: the report's summary, printed by test_the_report_is_printed).
MET = {
    'adaptive': ['converges to 2.5 mrad', 'settles to 0.03 rad in 2 s',
                 'error within 0.5 rad', 'current within 20 A',
                 'overshoot within 5 %'],
    'pid': ['converges to 2.5 mrad', 'settles to 0.03 rad in 2 s',
            'error within 0.75 rad', 'current within 20 A'],
    'frozen': ['error within 0.5 rad', 'current within 20 A'],
    'pid_ff': ['settles to 0.03 rad in 2 s', 'error within 0.5 rad',
               'current within 20 A', 'overshoot within 5 %'],
}


@pytest.fixture(scope='module')
def report():
    loops = {'adaptive': systems.adaptive_loop(monitor=False),
             'pid': systems.pid_loop(),
             'frozen': systems.adaptive_loop(adapt=False, monitor=False),
             'pid_ff': systems.feedforward_pid_loop()}
    return systems.verify(loops, GRID, TIMEPTS, V, REQUIREMENTS,
                          solve_ivp_kwargs=STUDY_TOLERANCES)


def test_the_report_is_printed(report):
    print(report.summary(failures=0))
    assert report.margins.shape == (4, len(GRID), len(REQUIREMENTS))


@pytest.mark.parametrize('label', LABELS)
@pytest.mark.parametrize('loop, requirement', [
    (loop, name) for loop, names in MET.items() for name in names])
def test_requirements_each_loop_meets(report, loop, requirement, label):
    check = report.check(loop, label, requirement)
    assert check.passed, check


def payload(label):
    return GRID[LABELS.index(label)].factors.get('payload', 1)


def test_known_limit_a_10_amp_24_volt_drive(report):
    """Documented, not hidden: the drive the adaptive loop asks for.

    The set-point is given as steps: at each step the reference model's
    acceleration ``yr''`` jumps with ``v``, the law's current command
    with it, and the PI current loop passes that jump to the voltage
    through its proportional gain.  Measured on the 0.5 ms grid: with
    three times the payload the adaptive loop asks for 16 A and about
    400 V; on the nominal plant for about 83 V, 59 V more than a 24 V
    drive gives; half the payload already asks for more than 24 V; only
    the arm without payload stays within it (see the robustness and the
    digital notebooks).
    """
    for label in LABELS:
        current = report.check('adaptive', label, 'a 10 A drive')
        voltage = report.check('adaptive', label, 'a 24 V drive')
        print(current, '|', voltage)
        assert current.passed == (payload(label) < 3), current
        if payload(label) >= 2:
            assert voltage.margin < -200, voltage
        assert voltage.passed == (payload(label) == 0), voltage
    assert report.check('adaptive', 'nominal', 'a 24 V drive').margin < -50


def test_known_weakness_light_arm_with_a_finite_current_loop():
    """Documented, not hidden: no payload, the notes' five-move scenario.

    The arm is 3.3 times lighter in inertia than the model says, so the
    law's gain estimate p_hat starts 3.3 times too high.  Through the
    1 ms lag of the nominal current loop (kp = 25 V/A) the loop then
    oscillates near horizontal (measured: largest error 0.32 rad, 18 A);
    with an ideal current, the design's assumption, the same case
    converges (largest error 0.032 rad).  A faster current loop
    (kp = 100 V/A) also copes.
    """
    timepts, v = systems.setpoint_steps([0.5, 1.5, 2.5, -1.0, 0.0], 4.0)
    light = systems.physical_variant(payload=0)
    arm_only = {k: light[k] for k in ('a1', 'a2', 'b0')}
    requirements = {'tracks to 0.1 rad after 1.5 s': tracks(0.1, after=1.5),
                    'error within 0.2 rad': tracks(0.2)}
    tol = {'solve_ivp_kwargs': STUDY_TOLERANCES}
    full = systems.verify({'motor': systems.adaptive_loop(monitor=False)},
                          [light], timepts, v, requirements, **tol)
    ideal = systems.verify({'ideal': systems.adaptive_loop(True,
                                                           monitor=False)},
                           [arm_only], timepts, v, requirements, **tol)
    print(full.summary(), ideal.summary(), sep='\n')
    assert not any(c.passed for c in full.checks())
    assert ideal.passed


# -- the comparison: adaptive against PID, from the study's records ----------

@pytest.mark.parametrize('label', LABELS)
def test_adaptive_error_is_below_the_pids_on_every_variant(study, label):
    # Measured: adaptive IAE 0.0024 to 0.61, PID 1.42 to 1.99 [rad s].
    assert study['adaptive'][label]['iae'] < study['pid'][label]['iae']


def spread(study, loop, moves):
    """Standard deviation across the grid of the IAE summed over moves."""
    return float(np.std([sum(study[loop][label]['move_iae'][k]
                             for k in moves) for label in LABELS]))


def test_second_pass_spread_is_smaller_for_the_adaptive_loop(study):
    """The comparison the toolbox exists to show.

    Over the second pass (moves 5-7, the same moves as 2-4), the adaptive
    loop's IAE varies less across the grid than the PID's: measured
    standard deviations 0.053 against 0.093 (ratio 0.56).
    """
    adaptive, pid = (spread(study, loop, range(4, 7))
                     for loop in ('adaptive', 'pid'))
    print(f"second-pass IAE spread: adaptive {adaptive:.4f}, PID "
          f"{pid:.4f}, ratio {adaptive / pid:.2f}")
    assert adaptive < pid


def test_first_pass_spread_is_about_the_pids(study):
    """Before it has adapted the spreads are alike: 0.092 and 0.093."""
    adaptive, pid = (spread(study, loop, range(1, 4))
                     for loop in ('adaptive', 'pid'))
    print(f"first-pass IAE spread: adaptive {adaptive:.4f}, PID {pid:.4f}")
    assert 0.5 < adaptive / pid < 1.5


def test_small_step_near_zero_favours_the_pid(study):
    """Labelled, not removed: move 1, 0 -> 0.5 rad near hanging.

    A small move near theta = 0 is where the linear design is at its best:
    the PID's IAE varies five times less across the grid (0.010 against
    0.051), because the adaptive loop has not adapted yet.
    """
    adaptive, pid = (spread(study, loop, [0])
                     for loop in ('adaptive', 'pid'))
    print(f"small-step IAE spread: adaptive {adaptive:.4f}, PID {pid:.4f}")
    assert pid < adaptive


def test_the_adaptive_loop_learns_where_the_model_was_most_wrong(study):
    """Second pass over first pass: 0.55 to 0.73 with two or three times
    the payload; about 1 near nominal (nothing to learn); up to 1.1 for
    the lighter arms, whose error grows slightly: honest, not hidden.
    The PID, time-invariant, repeats itself exactly (ratio 1).
    """
    ratios = {label: pass_ratio(study['adaptive'][label])
              for label in LABELS}
    print('adaptive second/first pass IAE:',
          {k: round(r, 2) for k, r in ratios.items()})
    heavy = [label for label, variant in zip(LABELS, GRID, strict=True)
             if variant.factors.get('payload', 1) >= 2]
    assert heavy and all(ratios[label] < 0.8 for label in heavy)
    assert np.mean(list(ratios.values())) < 1
    assert max(ratios.values()) < 1.25
    for label in LABELS:
        assert pass_ratio(study['pid'][label]) == pytest.approx(1, abs=1e-3)


# -- the causes apart: adaptation and feed-forward, one block swapped ---------

HEAVY = ('payload x2', 'payload x3', 'payload x3, friction x5')


def test_adaptation_is_what_copes_with_a_heavier_arm(study):
    """Frozen at the nominal model, the same law tracks far worse.

    Measured (IAE, rad s): payload x3: adaptive 0.60, frozen 3.7.  On the
    nominal plant the two are the same law on the right model.
    """
    for label in HEAVY:
        assert study['frozen'][label]['iae'] > \
            2 * study['adaptive'][label]['iae'], label
    assert study['frozen']['nominal']['iae'] == pytest.approx(
        study['adaptive']['nominal']['iae'], rel=0.05)


def test_feed_forward_is_what_wins_on_the_nominal_plant(study):
    """The PID with the nominal model's feed-forward tracks the nominal
    plant as well as the adaptive loop; the plain PID does not."""
    nominal = {loop: study[loop]['nominal']['iae'] for loop in study}
    assert nominal['pid_ff'] < 0.05 * nominal['pid']
    assert nominal['pid_ff'] < 2 * nominal['adaptive']
