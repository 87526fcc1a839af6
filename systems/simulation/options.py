"""A run's options as one value, their defaults, and the checks of the
solver's options every route applies.

`SimulationOptions` is everything `simulate` takes besides the loop, the
time grid, the set-point, the parameters and the estimates (after Drake's
``SimulatorConfig``): `simulate` builds it from its keywords, `sweep`,
`verify`, `worst_case` and `simulate_with_change` pass it on, and a
record's key hashes what it resolves to (`systems.sweeps.sweep`).

The one home of the defaults: `DEFAULT_SOLVER` (None: the fastest route
that applies, see `systems.simulation.routes`), `DEFAULT_TOLERANCES` and
`NUMPY_SOLVER`; `check_tolerances` refuses, by name, tolerances and step
sizes that no solver honours.
"""

import dataclasses
import difflib

import numpy as np

__all__ = ['SimulationOptions', 'DEFAULT_SOLVER', 'DEFAULT_TOLERANCES',
           'NUMPY_SOLVER', 'check_tolerances']


#: The default solver: None picks CVODE (BDF) on the compiled path (or,
#: without SUNDIALS, odeint's LSODA there) and `NUMPY_SOLVER` on the
#: others (`systems.simulation.routes.choice`); all cope with the stiff
#: motor (its 5 ms armature time constant and the 1 ms current loop).
DEFAULT_SOLVER = None

#: Tight enough for the Lyapunov identity to hold to about 1e-6.
DEFAULT_TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}

#: The solver of the numpy and python-control paths unless one is asked:
#: LSODA switches to a stiff (BDF) method when the motor's 5 ms armature
#: time constant and the 1 ms current loop make the problem stiff.
NUMPY_SOLVER = 'LSODA'


def _refuse(name, value, must):
    raise ValueError(f"{name} must be {must}, got {value!r:.60}")


def _number(name, value, must, positive=True, infinite=False,
            name_of=None):
    """`value` as a float, refused (as `name_of`, by default the entry
    of ``solve_ivp_kwargs``) where it is not `must`."""
    name_of = name_of or f"solve_ivp_kwargs[{name!r}]"
    if isinstance(value, bool) or np.ndim(value) != 0:
        _refuse(name_of, value, must)
    try:
        number = float(value)
    except (TypeError, ValueError):
        _refuse(name_of, value, must)
    if np.isnan(number) or (np.isinf(number) and not infinite) or \
            number < 0 or (positive and number == 0):
        _refuse(name_of, value, must)
    return number


def check_tolerances(kwargs, nstates, per_state=False):
    """Refuse tolerances and step sizes no solver can honour, by name.

    ``rtol`` and ``atol`` must be positive finite numbers (``atol`` also
    one per state where `per_state`, as `solve_ivp` takes it);
    ``max_step`` positive (``inf``: no limit) and ``first_step`` positive
    finite, where given.  An ``atol`` of 0 (pure relative error) fails
    inside the solvers as soon as a state passes through zero.
    """
    for name in ('rtol', 'atol'):
        if name not in kwargs:
            continue
        value = kwargs[name]
        if name == 'atol' and per_state and np.ndim(value) == 1 and \
                len(value) == nstates:
            for item in value:
                _number(name, item, 'positive finite numbers, one per state')
            continue
        _number(name, value, 'a positive finite number' + (
            f" (or {nstates} of them, one per state)"
            if name == 'atol' and per_state else ''))
    if 'max_step' in kwargs:
        _number('max_step', kwargs['max_step'], 'a positive number (inf: '
                'no limit)', infinite=True)
    if 'first_step' in kwargs and kwargs['first_step'] is not None:
        _number('first_step', kwargs['first_step'], 'a positive finite '
                'number')


@dataclasses.dataclass(frozen=True)
class SimulationOptions:
    """How a run is simulated: the options of `systems.simulate`, one value.

    Each field is the `simulate` keyword of the same name (see there);
    ``solve_ivp_kwargs`` holds `DEFAULT_TOLERANCES` unless given.  The
    values are checked where a run is checked
    (`systems.simulation.arguments.CheckedRun`), before any run.

    Attributes
    ----------
    initial_state : dict or None
        Initial values by state label.
    state_bounds : dict or None
        Bounds by state label overriding the blocks' own.
    step_budget : int or None
        Most solver steps of a run (None: the stall rule's default).
    solve_ivp_method : str or None
        The solver (None: `DEFAULT_SOLVER`).
    solve_ivp_kwargs : dict
        The solver's options, `DEFAULT_TOLERANCES` for those not given.
    path : str
        'auto', 'compiled', 'numpy' or 'python-control'.
    continued : bool
        The run continues one that ended at its first instant (as
        `simulate_with_change` continues): sampled blocks due there have
        run, their work is in the initial state.
    resolve_extremes : float or None
        Report the response where its signals may peak between the time
        points: a route that reports its solver's steps (CVODE) at every
        step it accepts, with the signals' slopes there
        (`systems.loops.signals.Slopes`); the others on the time points
        refined to this largest spacing [s] (`systems.simulation.grids.
        refine`).  None: at the time points only.
    """

    initial_state: dict = None
    state_bounds: dict = None
    step_budget: int = None
    solve_ivp_method: str = DEFAULT_SOLVER
    solve_ivp_kwargs: dict = None
    path: str = 'auto'
    continued: bool = False
    resolve_extremes: float = None

    def __post_init__(self):
        given = self.solve_ivp_kwargs
        if not isinstance(given, dict | None):
            raise TypeError(f"solve_ivp_kwargs must be a dict of solve_ivp "
                            f"options, got {given!r:.60}")
        if self.resolve_extremes is not None:
            object.__setattr__(self, 'resolve_extremes', _number(
                'resolve_extremes', self.resolve_extremes,
                'a positive finite number of seconds (or None)',
                name_of='resolve_extremes'))
        object.__setattr__(self, 'solve_ivp_kwargs',
                           {**DEFAULT_TOLERANCES, **(given or {})})

    @classmethod
    def of(cls, keywords, caller):
        """The options from `keywords` (a dict of `simulate`'s options).

        Raises
        ------
        TypeError
            For a name that is none of them, naming `caller` (the
            function given it) and suggesting the closest.
        """
        names = [field.name for field in dataclasses.fields(cls)]
        unknown = sorted(set(keywords) - set(names))
        if unknown:
            close = difflib.get_close_matches(unknown[0], names, n=2)
            hint = f" (did you mean {' or '.join(map(repr, close))}?)" \
                if close else ''
            raise TypeError(
                f"{caller}() got an unexpected keyword argument "
                f"{unknown[0]!r}{hint}; besides its own it takes simulate's "
                f"options {', '.join(names)}")
        return cls(**keywords)

    @classmethod
    def given(cls, options, keywords, caller):
        """`options`, or the options of `keywords` (`of`), not both.

        Raises
        ------
        TypeError
            For `options` that are no `SimulationOptions`, for keywords
            beside them, or an unknown keyword (naming `caller`).
        """
        if options is None:
            return cls.of(keywords, caller)
        if not isinstance(options, cls):
            raise TypeError(f"options must be a systems.SimulationOptions, "
                            f"got {options!r:.60}")
        if keywords:
            raise TypeError(
                f"{caller}() takes simulate's options either as options= "
                f"or as keywords, not both: {', '.join(sorted(keywords))} "
                "given beside options")
        return options

    def replace(self, **changes):
        """The same options with `changes` (names as the fields)."""
        return dataclasses.replace(self, **changes)
