"""A requirement's limit moved on a finished report, without a run.

A margin that is the limit less what the signals give (or what they give
less the limit) moves by the change of the limit on every response:
`VerifyReport.with_limit` is then `systems.verify` with the new limit, to
rounding, and it refuses what it cannot move that way.
"""

import math

import numpy as np
import pytest

import systems
from systems.errors import UnknownNameError
from systems.requirements import (
    Requirement,
    above,
    always,
    below,
    both,
    either,
    eventually,
    overshoot,
    peak,
    settles,
    tracks,
    within,
)

T, V = systems.setpoint_steps([1.0, -0.5], 1.0)
LOOPS = {'pid': systems.pid_loop(),
         'adaptive': systems.adaptive_loop(monitor=False)}
#: The nominal arm, a heavier gravity term, and a run that diverges (a
#: wrong sign of b0).
VARIANTS = [{}, {'a2': 30.0}, {'sign_b0': -1}]
#: Every kind whose margin a limit moves alone, and one that no limit
#: moves ('both').
REQUIREMENTS = {
    'current': peak('i', 10.0),
    'tracking': tracks(0.05, after=0.5),
    'settling': settles(0.8, 0.02),
    'overshoot': overshoot(5.0),
    'above': always(above('theta', -1.0)),
    'below': always(below('u', 24.0)),
    'reached': eventually(within('theta', 0.1, of='v'), 0.0, 0.5),
    'both': both(below('u', 24.0), above('u', -24.0)),
}
#: A new limit for each that moves.
LIMITS = {'current': 6.0, 'tracking': 0.1, 'settling': 0.05,
          'overshoot': 2.0, 'above': -0.2, 'below': 12.0, 'reached': 0.3}


def verified(requirements):
    # The adaptive loop's wrong sign diverges; the PID has no sign_b0.
    return {name: systems.verify({name: loop}, VARIANTS[:3 if name ==
                                 'adaptive' else 2], T, V, requirements)
            for name, loop in LOOPS.items()}


@pytest.fixture(scope='module')
def reports():
    return verified(REQUIREMENTS)


def assert_same_report(moved, fresh):
    """Equal but for the rounding of the margins' arithmetic."""
    assert moved.requirements == fresh.requirements
    assert moved.loops == fresh.loops and moved.errors == fresh.errors
    assert moved.values == fresh.values and moved.labels == fresh.labels
    np.testing.assert_allclose(moved.margins, fresh.margins, rtol=1e-13,
                               atol=1e-13)
    assert len(moved.records) == len(fresh.records)
    for a, b in zip(moved.records, fresh.records, strict=True):
        assert {**a, 'metrics': None} == {**b, 'metrics': None}
        if a['ok']:
            assert list(a['metrics']) == list(b['metrics'])
            np.testing.assert_allclose(list(a['metrics'].values()),
                                       list(b['metrics'].values()),
                                       rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize('requirement', LIMITS)
def test_a_moved_limit_is_a_fresh_verify_with_it(reports, requirement):
    limit = LIMITS[requirement]
    changed = {**REQUIREMENTS,
               requirement: REQUIREMENTS[requirement].with_limit(limit)}
    fresh = verified(changed)
    for name, report in reports.items():
        moved = report.with_limit(requirement, limit, name=requirement)
        assert_same_report(moved, fresh[name])
        # The verdicts follow: a check passes on the moved report where
        # it passes on the fresh one.
        assert moved.summary() == fresh[name].summary()


def test_a_run_that_diverged_stays_diverged(reports):
    report = reports['adaptive']
    moved = report.with_limit('current', 1e6)
    assert report.errors[0][2].startswith('DivergenceError')
    assert np.all(moved.margins[0, 2] == -math.inf)
    assert moved.errors == report.errors and not moved.passed


def test_the_default_name_is_the_new_requirement_s_own(reports):
    report = reports['pid']
    moved = report.with_limit('current', 12.5)
    assert moved.names[0] == 'peak |i| <= 12.5 A'
    assert moved.requirements[0][1] == peak('i', 12.5)
    assert moved.names[1:] == report.names[1:]
    # The report it came from is as it was.
    assert report.names[0] == 'current'
    assert report.requirements[0][1] == peak('i', 10.0)
    # The margin moves by the change of the limit, the peak stays.
    np.testing.assert_allclose(moved.margins[..., 0],
                               report.margins[..., 0] + 2.5, rtol=1e-13)


def test_a_requirement_no_limit_moves_alone_is_refused(reports):
    with pytest.raises(TypeError, match=r"'both' \('\(u <= 24 V and u >= "
                                        r"-24 V\)'\) has no limit"):
        reports['pid'].with_limit('both', 12.0)


def test_unknown_names_nan_and_clashing_names_are_refused(reports):
    report = reports['pid']
    with pytest.raises(UnknownNameError, match="'curent'.*'current'"):
        report.with_limit('curent', 12.0)
    with pytest.raises(ValueError, match='nan'):
        report.with_limit('current', math.nan)
    with pytest.raises(ValueError, match="another requirement named "
                                         "'tracking'"):
        report.with_limit('current', 12.0, name='tracking')
    with pytest.raises(ValueError, match='column'):
        report.with_limit('current', 12.0, name='loop')
    with pytest.raises(TypeError, match='name must be a string'):
        report.with_limit('current', 12.0, name=3)


class _Window(Requirement):
    """A kind of one's own that does not say how a limit moves it."""

    name, unit, limit = 'theta below 1 rad', 'rad', 1.0

    def signals(self):
        return {'theta'}

    def trace(self, t, signals):
        return self.limit - signals['theta']


def test_a_kind_that_does_not_say_is_refused():
    report = systems.verify({'pid': LOOPS['pid']}, [{}], T, V,
                            {'own': _Window()})
    with pytest.raises(TypeError, match="'own'.*has no limit"):
        report.with_limit('own', 2.0)
    with pytest.raises(TypeError, match='has no limit'):
        _Window().with_limit(2.0)


#: A record of signals with two moves, for the requirements alone.
TIME = np.linspace(0.0, 2.0, 401)
SIGNALS = {'v': np.where(TIME < 1.0, 0.5, -0.5),
           'theta': 0.5 * np.sin(3 * TIME), 'yr': 0.45 * np.sin(3 * TIME),
           'u': 30 * np.cos(5 * TIME), 'i': np.sin(7 * TIME)}


@pytest.mark.parametrize('requirement', [
    peak('i', 0.5), tracks(0.02, after=0.2), settles(0.5, 0.1),
    overshoot(5.0), below('u', 24.0), above('u', -10.0),
    always(within('theta', 0.3, of='v')), eventually(above('u', 3.0)),
    always(eventually(below('theta', 0.1), 0.0, 0.3), 0.0, 1.0)],
    ids=lambda requirement: requirement.name)
@pytest.mark.parametrize('limit', [-3.0, 0.0, 0.25, 40.0])
def test_the_margin_moves_by_the_slope_times_the_change(requirement, limit):
    moved = requirement.with_limit(limit)
    assert type(moved) is type(requirement) and moved.limit == limit
    expected = requirement.margin_of(TIME, SIGNALS) \
        + requirement.limit_slope * (limit - requirement.limit)
    assert moved.margin_of(TIME, SIGNALS) == pytest.approx(expected,
                                                           rel=1e-13)


@pytest.mark.parametrize('requirement, slope', [
    (below('u', 1.0), 1), (within('u', 1.0), 1), (peak('u', 1.0), 1),
    (tracks(0.1), 1), (settles(1.0, 0.1), 1), (overshoot(5.0), 1),
    (above('u', 1.0), -1), (always(above('u', 1.0)), -1),
    (eventually(above('u', 1.0), 0.0, 1.0), -1)],
    ids=lambda value: getattr(value, 'name', str(value)))
def test_the_slope_is_the_sign_of_the_limit_in_the_margin(requirement,
                                                          slope):
    assert requirement.limit_slope == slope


@pytest.mark.parametrize('combination', [
    both(below('u', 1.0), above('u', -1.0)),
    either(below('u', 1.0), below('u', 2.0)),
    always(both(below('u', 1.0), above('u', -1.0)))],
    ids=lambda requirement: requirement.name)
def test_a_combination_has_no_slope_and_no_new_limit(combination):
    assert combination.limit_slope is None
    with pytest.raises(TypeError, match='has no limit'):
        combination.with_limit(3.0)
