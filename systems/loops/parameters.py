"""Parameter sets: the physical arm, its mapping to a1..a5, b0, and gains.

The plant is a brushed-DC-motor-driven single-link arm with a payload
whose values recur in the literature on electrically driven single-link
robots (Dawson and co-workers): `NOMINAL_PHYSICAL` lists them, and
`plant_parameters` maps them to the parameters ``a1..a5, b0`` of the
plant's equations (11) and of the motor (``docs/derivation.md``).  The
seed paper gives no numbers.  `PARAMETERS` gives the unit and meaning of
every name here and of every parameter of the toolbox's blocks (the
documentation's parameter table reads them there).
"""

import math
from typing import NamedTuple

from blocks.checks import check_nonnegative, check_positive
from systems.errors import UnknownNameError

__all__ = ['NOMINAL_PHYSICAL', 'NOMINAL_PLANT', 'NOMINAL_GAINS',
           'NOMINAL_ESTIMATES', 'plant_parameters', 'pid_gains', 'Parameter',
           'PARAMETERS']


class Parameter(NamedTuple):
    """A parameter's name, unit and meaning.

    Attributes
    ----------
    name : str
        Its name: a block's parameter (``'c1'``), construction argument
        (``'seed'``) or a physical quantity of `NOMINAL_PHYSICAL`
        (``'M0'``).
    unit : str
        Its unit (``'kg'``); '' where it has none (a sign, a flag, or a
        gain of the adaptive law whose Lyapunov function adds squares of
        errors of different units, see the signal ``V``).
    meaning : str
        What it is, in a few words.
    """

    name: str
    unit: str
    meaning: str


def _parameters(*rows):
    return {row[0]: Parameter(*row) for row in rows}


#: Every parameter of the toolbox's blocks and every physical quantity of
#: the arm by name: its unit and meaning (one vocabulary, as
#: `systems.loops.signals.SIGNALS` is for signals; python-control gives a
#: loop's blocks one namespace of parameters, so a name means one thing).
PARAMETERS = _parameters(
    # The physical arm (NOMINAL_PHYSICAL; plant_parameters maps it).
    ('J', 'kg m^2', 'rotor inertia'),
    ('m', 'kg', 'link mass (a uniform rod pivoting at one end)'),
    ('L0', 'm', 'link length'),
    ('M0', 'kg', 'payload mass (a solid sphere at the tip)'),
    ('R0', 'm', 'payload radius'),
    ('B0', 'N m s/rad', 'viscous friction'),
    ('L', 'H', 'armature inductance'),
    ('R', 'ohm', 'armature resistance'),
    ('Kt', 'N m/A', 'torque constant'),
    ('Kb', 'V s/rad', 'back-emf constant'),
    ('g', 'm/s^2', 'gravity'),
    # The plant's equations: the arm (eq. 11) and the motor.
    ('a1', '1/s', 'viscous friction over inertia, B0/Jt'),
    ('a2', '1/s^2', 'gravity torque over inertia, (m/2 + M0) L0 g/Jt'),
    ('b0', 'rad/(A s^2)', 'torque constant over inertia, Kt/Jt'),
    ('a3', 'A/rad', 'back-emf constant over inductance, Kb/L'),
    ('a4', '1/s', 'resistance over inductance, R/L'),
    ('a5', 'A/(V s)', 'inverse inductance, 1/L'),
    # The reference model (eq. 16).
    ('lam1', '1/s^2', 'reference model: squared natural frequency'),
    ('lam2', '1/s', 'reference model: damping coefficient, 2 zeta wn'),
    # The filters (eq. 15) and the adaptive law (eqs. 13-14).
    ('k1', '1/s', "observer gain (first row of A0), the filters' and the "
     "law's"),
    ('k2', '1/s^2', "observer gain (second row of A0), the filters' and "
     "the law's"),
    ('c1', '1/s', 'error feedback gain of the first backstepping step'),
    ('c2', '1/s', 'error feedback gain of the second backstepping step'),
    ('d1', '', 'nonlinear damping weight of the observer error'),
    ('gamma_p', '', 'adaptation gain of p_hat'),
    ('Gamma', '', 'adaptation gain of [a1_hat, a2_hat, b0_hat] '
     '(symmetric positive definite; a scalar means a diagonal)'),
    ('sign_b0', '', 'sign of b0, the only plant fact the law knows'),
    ('adapt', '', '1 adapts the estimates (the paper), 0 freezes them'),
    # The PI current loop (eq. 17).
    ('kp', 'V/A', 'current loop: proportional gain'),
    ('Ti', 's', 'current loop: integral time (nominal L/R)'),
    ('u_max', 'V', 'voltage limit of the drive (inf: unlimited)'),
    # The PID position controller and its feed-forward.
    ('pid_kp', 'A/rad', 'PID: proportional gain'),
    ('pid_ki', 'A/(rad s)', 'PID: integral gain'),
    ('pid_kd', 'A s/rad', 'PID: derivative gain'),
    ('pid_tf', 's', 'PID: time constant of the derivative filter'),
    ('a1n', '1/s', "feed-forward's model of a1"),
    ('a2n', '1/s^2', "feed-forward's model of a2"),
    ('b0n', 'rad/(A s^2)', "feed-forward's model of b0"),
    # The angle sensor: parameters, then construction arguments.
    ('noise_std', 'rad', 'angle sensor: standard deviation of the noise'),
    ('quantization', 'rad', 'angle sensor: resolution (0: exact)'),
    ('bandwidth', 'Hz', 'angle sensor: highest frequency of the noise'),
    ('seed', '', 'angle sensor: seed of the noise'),
    ('duration', 's', 'angle sensor: period of the noise'),
)

#: Physical quantities of the nominal arm (SI units).
NOMINAL_PHYSICAL = {
    'J': 1.625e-3,      # rotor inertia [kg m^2]
    'm': 0.506,         # link mass [kg]
    'L0': 0.305,        # link length [m]
    'M0': 0.434,        # payload mass [kg]
    'R0': 0.023,        # payload radius [m]
    'B0': 16.25e-3,     # viscous friction [N m s/rad]
    'L': 25.0e-3,       # armature inductance [H]
    'R': 5.0,           # armature resistance [ohm]
    'Kt': 0.90,         # torque constant [N m/A]
    'Kb': 0.90,         # back-emf constant [V s/rad]
    'g': 9.8,           # gravity [m/s^2]
}


def plant_parameters(**physical):
    """Map physical quantities of the arm to the paper's a1..a5 and b0.

    Any quantity of `NOMINAL_PHYSICAL` may be given; the others keep
    their nominal values.  The link is a uniform rod of mass ``m`` and
    length ``L0`` pivoting at one end, the payload a solid sphere of mass
    ``M0`` and radius ``R0`` at its tip::

        Jt  = J + m*L0^2/3 + M0*L0^2 + 2*M0*R0^2/5
        Mgl = m*L0*g/2 + M0*L0*g
        a1 = B0/Jt,  a2 = Mgl/Jt,  b0 = Kt/Jt,
        a3 = Kb/L,   a4 = R/L,     a5 = 1/L

    Parameters
    ----------
    **physical : float
        Overrides of `NOMINAL_PHYSICAL`, e.g. ``M0=0.868`` (payload
        doubled), ``B0=3*16.25e-3``, ``R=6.0``.

    Returns
    -------
    dict
        ``a1, a2, b0`` (arm) and ``a3, a4, a5`` (motor).

    Raises
    ------
    KeyError
        For a name that is not a physical quantity of the arm.
    ValueError
        For a non-physical value (negative mass or friction, non-positive
        inertia, inductance, resistance or torque constant).
    """
    unknown = sorted(set(physical) - set(NOMINAL_PHYSICAL))
    if unknown:
        raise UnknownNameError('physical quantity', unknown,
                               NOMINAL_PHYSICAL)
    q = {**NOMINAL_PHYSICAL, **physical}
    for name in ('m', 'L0', 'M0', 'R0', 'B0', 'g'):
        check_nonnegative(name, q[name])
    for name in ('J', 'L', 'R', 'Kt', 'Kb'):
        check_positive(name, q[name])

    Jt = q['J'] + q['m'] * q['L0']**2 / 3 + q['M0'] * q['L0']**2 \
        + 2 * q['M0'] * q['R0']**2 / 5
    Mgl = (q['m'] / 2 + q['M0']) * q['L0'] * q['g']
    return {'a1': q['B0'] / Jt, 'a2': Mgl / Jt, 'b0': q['Kt'] / Jt,
            'a3': q['Kb'] / q['L'], 'a4': q['R'] / q['L'], 'a5': 1 / q['L']}


#: The nominal plant, a1..a5 and b0 of the physical arm above.
NOMINAL_PLANT = plant_parameters()

#: Nominal gains.  Reference model: critically damped double pole at
#: s = -4 (2 % settling in about 1.5 s, no overshoot).  Adaptive law:
#: c1 = c2 = 5, k1 = 20, k2 = 100, d1 = 1, gamma_p = 1, Gamma = I, a
#: starting point checked on the nominal arm (docs/parameters.md, "The
#: gains").  Current loop: Ti = L/R = 5 ms puts the PI zero at the
#: armature pole -R/L = -200 rad/s, nearly cancelling it (the back-emf
#: moves the pole to about -197 rad/s; docs/derivation.md, choice C), and
#: kp = 25 V/A gives a current-loop bandwidth of about kp/L = 1000 rad/s,
#: 250 times the reference model's, so that the current follows its
#: command as the design assumes (with kp = 2 V/A the tracking error
#: from the true estimates grows ninetyfold and the peak current more
#: than doubles).  The drive is
#: unlimited (u_max = inf) unless a voltage limit is given.
NOMINAL_GAINS = {
    'lam1': 16.0, 'lam2': 8.0,
    'c1': 5.0, 'c2': 5.0, 'k1': 20.0, 'k2': 100.0, 'd1': 1.0,
    'gamma_p': 1.0, 'Gamma': 1.0, 'sign_b0': 1.0,
    'kp': 25.0, 'Ti': NOMINAL_PHYSICAL['L'] / NOMINAL_PHYSICAL['R'],
    'u_max': math.inf,
}

#: Default initial estimates: the nominal model's values (what an engineer
#: who believes the model would start from), with p = 1/b0.
NOMINAL_ESTIMATES = {
    'a1': NOMINAL_PLANT['a1'], 'a2': NOMINAL_PLANT['a2'],
    'b0': NOMINAL_PLANT['b0'], 'p': 1 / NOMINAL_PLANT['b0'],
}


def pid_gains(plant=None, pole=8.0, filter_time=2e-3):
    """PID gains by pole placement on the arm linearized at theta = 0.

    With an ideal current loop the arm linearized at the hanging position
    is ``theta'' = b0*i - a1*theta' - a2*theta``; the PID of
    `blocks.pid_position_controller` (ideal derivative) then gives the
    characteristic polynomial
    ``s^3 + (a1 + b0*kd) s^2 + (a2 + b0*kp) s + b0*ki``, matched to
    ``(s + pole)^3``.  The default triple pole at s = -8 is twice as fast
    as the reference model's double pole at s = -4, so the PID follows
    the same reference trajectory ``yr`` with a response comparable to the
    adaptive loop's.  The derivative filter (2 ms) is 60 times faster
    than the closed loop and 2 times slower than the current loop.

    Parameters
    ----------
    plant : dict, optional
        ``a1, a2, b0`` of the model the PID is tuned on (default nominal).
    pole : float, optional
        Magnitude of the triple closed-loop pole [rad/s], > 0.
    filter_time : float, optional
        Time constant of the derivative filter [s], > 0.

    Returns
    -------
    dict
        ``pid_kp, pid_ki, pid_kd, pid_tf``.
    """
    plant = NOMINAL_PLANT if plant is None else plant
    a1, a2, b0 = plant['a1'], plant['a2'], plant['b0']
    pole = check_positive('pole', pole)
    gains = {'pid_kp': (3 * pole**2 - a2) / b0, 'pid_ki': pole**3 / b0,
             'pid_kd': (3 * pole - a1) / b0,
             'pid_tf': check_positive('filter_time', filter_time)}
    bad = [k for k, value in gains.items() if value < 0 or
           not math.isfinite(value)]
    if bad:
        raise ValueError(f"pole {pole} too slow for this plant: "
                         f"negative gain(s) {', '.join(bad)}")
    return gains
