"""Requirements' margins: hand-computed values, and rtamt on the same traces.

The margins are signal temporal logic's robustness in physical units;
rtamt (a maintained STL monitor, discrete-time semantics) computes the
same numbers on the same samples, to 1e-9.
"""

import math

import control as ct
import numpy as np
import pytest

import systems
from systems import requirements as req
from systems.errors import UnknownNameError
from systems.loops.signals import signals_of


def response(t, v, **outputs):
    """A response with the given outputs and set-point ``v``."""
    t = np.asarray(t, dtype=float)
    labels = list(outputs)
    data = np.vstack([np.broadcast_to(outputs[k], t.shape) for k in labels])
    return ct.TimeResponseData(t, data, inputs=np.broadcast_to(v, t.shape),
                               output_labels=labels, input_labels=['v'])


T = np.arange(11) * 0.1                      # 0, 0.1, ..., 1.0 s
CURRENT = np.array([0, 1, 2, 3, 11, 5, -12, 7, 8, 9, 4.0])


def test_peak_is_the_limit_less_the_largest_magnitude():
    resp = response(T, 0.0, i=CURRENT)
    assert req.peak('i', 10).margin(resp) == pytest.approx(10 - 12)
    assert req.peak('i', 15).margin(resp) == pytest.approx(3)
    assert req.peak('i', 10).unit == 'A' and req.peak('u', 24).unit == 'V'


def test_predicates_and_windows_by_hand():
    resp = response(T, 0.0, i=CURRENT)
    # i <= 5 over [0.2, 0.4] s: samples 2, 3, 4 -> 5 - 11.
    assert req.always(req.below('i', 5), 0.2, 0.4).margin(resp) == \
        pytest.approx(-6)
    # i >= 8 somewhere in [0.7, 1.0]: sample 9 (9) -> 1.
    assert req.eventually(req.above('i', 8), 0.7, 1.0).margin(resp) == \
        pytest.approx(1)
    # |i - 4| <= 1 at t = 0: 1 - 4.
    assert req.within('i', 1, of=4).margin(resp) == pytest.approx(-3)
    # Windows past the record: always of nothing holds, eventually not.
    assert req.always(req.below('i', 0), 2, 3).margin(resp) == math.inf
    assert req.eventually(req.below('i', 0), 2, 3).margin(resp) == -math.inf


def test_nested_windows_slide_over_each_time_point():
    resp = response(T, 0.0, i=CURRENT)
    # eventually in [0, 0.3] of (always in [0, 0.2] of i <= 9):
    # window minima of 9 - i over 3 samples from k = 0..3: 7, 6, -2, -2.
    inner = req.always(req.below('i', 9), 0, 0.2)
    assert req.eventually(inner, 0, 0.3).margin(resp) == pytest.approx(7)


def test_both_and_either_are_min_and_max_of_the_same_unit():
    resp = response(T, 0.0, i=CURRENT, i_ref=CURRENT / 2)
    a, b = req.peak('i', 10), req.peak('i_ref', 10)
    assert req.both(a, b).margin(resp) == pytest.approx(-2)
    assert req.either(a, b).margin(resp) == pytest.approx(4)
    with pytest.raises(ValueError, match="'A' and 'V'"):
        req.both(a, req.peak('u', 24))


def two_moves():
    """Set-point 1 then 2 rad, 1 s each at 0.1 s; theta and yr known."""
    t = np.arange(21) * 0.1
    v = np.where(t < 1.0 - 1e-12, 1.0, 2.0)
    theta = np.concatenate([np.linspace(0, 1.1, 9), [1.05, 1.0],
                            np.linspace(1.2, 2.05, 10)])
    yr = theta + np.where(t >= 1.5, 0.01, 0.2)
    return t, v, theta, yr


def test_tracks_settles_and_overshoot_by_hand():
    t, v, theta, yr = two_moves()
    resp = response(t, v, theta=theta, yr=yr)
    # Move 0: samples 0-9, move 1 starts at sample 9 (0.9 s, before the
    # step).  From 0.5 s after each move |theta - yr| is 0.2 but 0.01
    # from 1.5 s on: the margin is that of move 0's tail.
    assert req.tracks(0.25, after=0.5).margin(resp) == pytest.approx(0.05)
    # settles: move 1 from 0.9 + 0.6 = 1.5 s: |theta - 2| <= 0.1 -> the
    # worst of samples 15..20 against 2 (and move 0's 0.6..0.8 s).
    move1 = np.abs(theta[15:] - 2).max()
    move0 = np.abs(theta[6:9] - 1).max()
    assert req.settles(0.6, 0.1).margin(resp) == \
        pytest.approx(0.1 - max(move0, move1))
    # overshoot: move 0 (samples 0-8) from theta(0) = 0 to 1 reaches 1.1
    # (10 %); move 1 from 1 to 2 reaches 2.05 (5 %): margin 20 - 10 %.
    assert req.overshoot(20).margin(resp) == pytest.approx(10)
    assert req.overshoot(20).unit == '%'


class Rests(req.MoveRequirement):
    """A new requirement kind, as a user adds one: one class.  The arm's
    speed within `limit` [rad/s] from `after` [s] after each move."""

    unit = 'rad/s'
    reads = frozenset({'omega'})

    @property
    def name(self):
        return f'rests |omega| <= {self.limit:g} rad/s after {self.after:g} s'

    def on_move(self, t, signals, k, move, span):
        return self.gated(t, np.abs(signals['omega'][span]), k, move, span)


def test_a_new_requirement_kind_is_one_class():
    t, v, theta, yr = two_moves()
    omega = np.gradient(theta, t)
    resp = response(t, v, theta=theta, yr=yr, omega=omega)
    rests = Rests(0.5, after=0.3)
    # Moves start at samples 0 and 9 (0.9 s): gated from 0.3 s and 1.2 s.
    gated = np.r_[omega[3:9], omega[12:]]
    assert rests.margin(resp) == pytest.approx(0.5 - np.abs(gated).max())
    assert rests.signals() == {'theta', 'v', 'omega'}
    assert rests.unit == 'rad/s'
    # It composes and is checked like the toolbox's own kinds.
    assert req.both(rests, Rests(0.1)).margin(resp) == pytest.approx(
        min(rests.margin(resp), Rests(0.1).margin(resp)))
    loop = systems.pid_loop()
    timepts, setpoint = systems.setpoint_steps([0.5, 0.0], hold=1.5)
    report = systems.verify({'pid': loop}, [systems.physical_variant()],
                            timepts, setpoint,
                            {'rests': Rests(0.05, after=1.2)},
                            resolution=None)
    resp = systems.simulate(loop, timepts, setpoint)
    assert report.margins[0, 0, 0] == pytest.approx(
        Rests(0.05, after=1.2).margin(resp), rel=1e-12)
    with pytest.raises(UnknownNameError, match='omega'):
        Rests(0.05).margin(response(t, v, theta=theta, yr=yr))


def test_a_window_that_checks_nothing_is_refused():
    t, v, theta, yr = two_moves()
    with pytest.raises(ValueError, match='checks nothing of move'):
        req.settles(5.0, 0.1).margin(response(t, v, theta=theta, yr=yr))


def test_unknown_and_non_finite_signals_are_refused():
    resp = response(T, 0.0, i=CURRENT)
    with pytest.raises(UnknownNameError, match="'u'"):
        req.peak('u', 24).margin(resp)
    with pytest.raises(ValueError, match="not finite"):
        req.peak('i', 10).margin(response(T, 0.0, i=CURRENT * np.nan))


def test_bad_limits_and_windows_are_refused():
    with pytest.raises(ValueError, match='nan'):
        req.peak('i', float('nan'))
    with pytest.raises(ValueError, match='start <= end'):
        req.always(req.below('i', 1), 2, 1)
    with pytest.raises(ValueError, match='after'):
        req.tracks(0.1, after=-1)


# -- rtamt's discrete-time monitor on the same traces -------------------------

@pytest.fixture(scope='module')
def paper_trace():
    t, v = systems.setpoint_steps(systems.PAPER_SETPOINTS, systems.PAPER_HOLD)
    return systems.simulate(systems.adaptive_loop(monitor=False), t, v)


def rtamt_robustness(formula, signals, n):
    """rtamt's robustness at the first sample, time in samples."""
    rtamt = pytest.importorskip(
        'rtamt', reason='rtamt installs on Python < 3.13 only (test extra)')
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in signals:
        spec.declare_var(name, 'float')
    spec.declare_var('out', 'float')
    spec.set_sampling_period(1, 's', 0.1)
    spec.spec = f'out = {formula}'
    spec.parse()
    data = {'time': list(range(n)),
            **{k: [float(x) for x in s] for k, s in signals.items()}}
    return spec.evaluate(data)[0][1]


def test_margins_agree_with_rtamt(paper_trace):
    t, s = signals_of(paper_trace)
    dt, n = t[1] - t[0], t.size
    cases = [
        (req.peak('i', 10), 'always(abs(i) <= 10)'),
        (req.peak('u', 24), 'always(abs(u) <= 24)'),
        (req.always(req.below('i', 2), 1.0, 3.0), 'always[200:600](i <= 2)'),
        (req.eventually(req.within('theta', 0.01, of='v'), 2.0, 4.0),
         'eventually[400:800](abs(theta - v) <= 0.01)'),
        (req.both(req.peak('i', 10), req.always(req.above('i_ref', -3))),
         '(always(abs(i) <= 10)) and (always(i_ref >= -3))'),
        (req.either(req.peak('i', 3), req.peak('i_ref', 3)),
         '(always(abs(i) <= 3)) or (always(abs(i_ref) <= 3))'),
        (req.eventually(req.always(req.within('theta', 0.02, of='v'),
                                   0, 1.0), 0, 2.0),
         'eventually[0:400](always[0:200](abs(theta - v) <= 0.02))'),
    ]
    for requirement, formula in cases:
        names = sorted(requirement.signals())
        ours = requirement.margin(paper_trace)
        theirs = rtamt_robustness(formula, {k: s[k] for k in names}, n)
        assert ours == pytest.approx(theirs, abs=1e-9), formula
    # The move requirements: rtamt's `always` over each move's window.
    moves = req.moves(t, s['v'], s['theta'])
    after = round(1.5 / dt)
    windows = [f'always[{m.first + after}:{m.stop - 1}]'
               f'(abs(theta - yr) <= 0.05)' for m in moves]
    theirs = min(rtamt_robustness(w, {'theta': s['theta'], 'yr': s['yr']}, n)
                 for w in windows)
    ours = req.tracks(0.05, after=1.5).margin(paper_trace)
    assert ours == pytest.approx(theirs, abs=1e-9)
    over = []
    for m in moves:
        size = m.target - m.origin
        gain = 100 * np.sign(size) / abs(size)
        over.append(rtamt_robustness(
            f'always[{m.first}:{m.stop - 1}]'
            f'((theta - {float(m.target)!r}) * {float(gain)!r} <= 5)',
            {'theta': s['theta']}, n))
    assert req.overshoot(5).margin(paper_trace) == \
        pytest.approx(min(over), abs=1e-9)
