"""Plant changes during a run: parameters that switch at a given time."""

import control as ct
import numpy as np

from blocks.checks import check_finite
from systems.loops.checks import check_loop, validate_params
from systems.loops.parameters import plant_parameters
from systems.loops.signals import (
    SLOPES_ATTRIBUTE,
    STEPS_ATTRIBUTE,
    LeftLimits,
    Slopes,
    signals_of,
    slopes_of,
)
from systems.loops.steps import Steps
from systems.simulation.arguments import time_and_setpoint, time_grid
from systems.simulation.options import SimulationOptions
from systems.simulation.simulator import simulate

__all__ = ['simulate_with_change', 'payload_change']

#: The arm's parameters that depend on the payload (a3..a5 do not).
_ARM_KEYS = ('a1', 'a2', 'b0')


def payload_change(M0, **physical):
    """The arm's parameters with another payload, for `params_after`.

    Only ``a1, a2, b0`` are returned: the payload changes the inertia
    ``Jt`` (hence ``a1 = B0/Jt`` and ``b0 = Kt/Jt``) and the gravity
    torque (``a2``); the motor's ``a3..a5`` are untouched, so a changed
    motor given in `params` stays in force after the change.

    Parameters
    ----------
    M0 : float
        Payload mass after the change [kg], >= 0 (nominal 0.434 kg).
    **physical : float
        Other physical quantities of `plant_parameters` (nominal unless
        given).

    Returns
    -------
    dict
        ``a1, a2, b0`` of the arm carrying the payload `M0`.

    Examples
    --------
    >>> after = payload_change(2 * NOMINAL_PHYSICAL['M0'])  # doctest: +SKIP
    >>> resp = simulate_with_change(loop, t, v, 6.0, after)  # doctest: +SKIP
    """
    arm = plant_parameters(M0=M0, **physical)
    return {key: arm[key] for key in _ARM_KEYS}


def _change_grid(timepts, v, change_time):
    """The grid with `change_time` on it, the set-point on it and the
    index of that point (a set-point given as steps stays steps).

    A grid point within rounding (1e-9 of the span) of `change_time` is
    taken as the change, unless it is the first or the last: then
    `change_time` is inserted, and each segment must be a span the solver
    can step across (`time_grid`).
    """
    steps = v if isinstance(v, Steps) else None
    timepts, v = time_and_setpoint(timepts, v)
    change_time = check_finite('change_time', change_time)
    t0, tf = timepts[0], timepts[-1]
    inside = f"the open interval ({t0:.6g}, {tf:.6g}) of timepts"
    if not t0 < change_time < tf:
        raise ValueError(f"change_time ({change_time:.6g}) must lie in "
                         f"{inside}")
    k = int(np.argmin(np.abs(timepts - change_time)))
    if 0 < k < timepts.size - 1 and \
            abs(timepts[k] - change_time) <= 1e-9 * (tf - t0):
        return timepts, v if steps is None else steps, k
    k = int(np.searchsorted(timepts, change_time))
    timepts_ = np.insert(timepts, k, change_time)
    for name, segment in (('before', timepts_[:k + 1]),
                          ('after', timepts_[k:])):
        try:
            time_grid(segment)
        except ValueError as error:
            raise ValueError(
                f"change_time ({change_time:.17g}) lies in {inside} but "
                f"too near its {'start' if name == 'before' else 'end'}: "
                f"the run {name} the change would span "
                f"{segment[-1] - segment[0]:.3g} s, which the solver "
                f"cannot step across (simulate's rule for timepts: "
                f"{error}); give a change_time farther inside") from None
    if steps is not None:
        return timepts_, steps.on(timepts_), k
    # python-control interpolates v linearly: the inserted sample keeps it.
    return (timepts_, np.insert(v, k, np.interp(change_time, timepts, v)),
            k)


def simulate_with_change(loop, timepts, v, change_time, params_after, *,
                         params=None, estimates=None, options=None,
                         **simulate_kwargs):
    """Simulate a loop whose parameters switch at `change_time`.

    The loop runs with `params` up to `change_time`, then continues from
    the state reached there with `params` updated by `params_after` (the
    whole state carries over: arm, motor, filters, estimates, integrators).
    Use it for a payload picked up or dropped during the run
    (``params_after=payload_change(M0)``), or any other switch of a block
    parameter, e.g. a gain.

    The switch applies to every block that has the parameter, including
    the adaptive loop's monitor, whose "truth" switches too: ``V`` jumps at
    the change (the parameter errors change at once), and the identity
    ``V + dissipated = V(0)`` holds on each side of it separately, with
    ``V(change_time)`` after the jump in place of ``V(0)`` afterwards.

    Parameters
    ----------
    loop : InterconnectedSystem
        A loop from `adaptive_loop`, `pid_loop` or `closed_loop`.
    timepts : array_like
        Increasing time points [s].  If `change_time` is not one of them
        (to within ``1e-9`` of the span) it is inserted, so the response
        then has one more point than `timepts`.
    v : float or array_like
        Desired angle [rad], as for `simulate`.
    change_time : float
        Time of the switch [s], in the open interval ``(timepts[0],
        timepts[-1])``; near an end, each of the two runs must still be a
        span the solver can step across (`systems.simulate`'s rule for
        `timepts`: at least 1e-150 s and 100 floating-point spacings).
    params_after : dict
        Parameters that change, by name; others keep their values in
        `params` (or the loop's defaults).
    params : dict, optional
        Parameters before the change, as for `simulate`.
    estimates : dict, optional
        Initial estimates at the start, as for `simulate`.
    options : SimulationOptions, optional
        `simulate`'s options as one value, instead of the keywords.
    **simulate_kwargs
        Other keyword arguments of `simulate` (``solve_ivp_method``,
        ``solve_ivp_kwargs``; ``initial_state`` is the state at the
        start).  Both segments use the same solver and tolerances.

    Returns
    -------
    TimeResponseData
        One response over the whole grid, outputs, states and input
        addressed by name as from `simulate`.  At `change_time` the
        response reports the values just after the switch (states are
        continuous; outputs that read the parameters, like the monitor's,
        jump there).

    Raises
    ------
    UnknownNameError
        For a name in `params` or `params_after` that the loop does not
        have, before anything is simulated (and, from `simulate`, in
        `estimates` or ``initial_state``).
    ValueError
        For a parameter value a block refuses (``systems.validate_params``),
        a `change_time` outside the span or too near one of its ends
        (naming ``change_time`` and the interval), time points or
        set-points that
        `systems.simulate` would refuse (`systems.loops.checks`), or a loop
        with a parameter clash (`systems.check_loop`), before anything is
        simulated.
    TypeError
        For a loop that is not a python-control system, a `params_after`
        that is not a dict of parameters, or a value of the wrong type.
    """
    options = SimulationOptions.given(options, simulate_kwargs,
                                      'simulate_with_change')
    check_loop(loop)
    if not isinstance(params_after, dict):
        raise TypeError(f"params_after must be a dict of parameter values, "
                        f"got {params_after!r}")
    params = dict(params or {})
    # Both parameter sets are checked before anything is simulated.
    validate_params(loop, params)
    validate_params(loop, params_after)
    timepts, v, k = _change_grid(timepts, v, change_time)

    first, second = ((v[:k + 1], v[k:]) if not isinstance(v, Steps) else
                     (v.on(timepts[:k + 1]), v.on(timepts[k:])))
    before = simulate(loop, timepts[:k + 1], first, params=params,
                      estimates=estimates, options=options)
    after = simulate(
        loop, timepts[k:], second, params={**params, **params_after},
        options=options.replace(initial_state=dict(zip(
            loop.state_labels, before.x[:, -1], strict=True)),
            continued=True))

    def joined(first, second):
        return np.concatenate([first[..., :-1], second], axis=-1)

    resp = ct.TimeResponseData(
        joined(before.t, after.t), joined(before.y, after.y),
        joined(before.x, after.x), joined(before.u, after.u),
        issiso=before.issiso, output_labels=before.output_labels,
        input_labels=before.input_labels, state_labels=before.state_labels,
        sysname=loop.name, title=f"Input/output response for {loop.name}, "
        f"parameters changed at t = {timepts[k]:g} s",
        transpose=before.transpose, return_x=before.return_x,
        squeeze=before.squeeze, success=before.success and after.success,
        message=after.message if before.success else before.message)
    if isinstance(v, Steps):
        setattr(resp, STEPS_ATTRIBUTE, {'v': v})
    slopes = _joined_slopes(before, after, joined)
    if slopes is not None:
        setattr(resp, SLOPES_ATTRIBUTE, slopes)
    return resp


def _joined_slopes(first, second, joined):
    """The `Slopes` of two runs joined where the second starts (None
    where they have none): the change is a restart, the first run's last
    point its left limit."""
    before, after = slopes_of(first), slopes_of(second)
    if before is None or after is None:
        return None
    instant, values = signals_of(first)

    def last(values):
        return {name: np.asarray(values[name])[-1:] for name in before.slopes}

    def chained(*parts):
        return {name: np.concatenate([part[name] for part in parts])
                for name in parts[0]}

    if before.left.time.size and before.left.time[-1] == instant[-1]:
        # The change comes at one of the first run's restarts (a sample,
        # a jump): its left limit there is the value before it, where the
        # first run's last point is the value after.
        left = LeftLimits(
            np.concatenate([before.left.time, after.left.time]),
            chained(before.left.values, after.left.values),
            chained(before.left.slopes, after.left.slopes))
    else:
        left = LeftLimits(
            np.concatenate([before.left.time, instant[-1:],
                            after.left.time]),
            chained(before.left.values, last(values), after.left.values),
            chained(before.left.slopes, last(before.slopes),
                    after.left.slopes))
    kinks = LeftLimits(
        np.concatenate([before.kinks.time, after.kinks.time]),
        chained(before.kinks.values, after.kinks.values),
        chained(before.kinks.slopes, after.kinks.slopes))
    return Slopes({name: joined(before.slopes[name], after.slopes[name])
                   for name in before.slopes}, left, kinks,
                  before.resolution)
