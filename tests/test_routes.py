"""The routes: one seam for solvers, each route python-control's answer.

Every route of `systems.simulation.routes.REGISTRY` must give python-control's
response to 1e-6 (scaled) on the adaptive loop; with SUNDIALS hidden
(``INTERLACED_SUNDIALS=0``) the compiled LSODA route runs and says so,
once; `systems.simulation.routes.status` names the route and what faster ones
lack; tolerances no solver can honour are refused by name on every route.
"""

import warnings

import control as ct
import numpy as np
import pytest

import blocks
import systems
from systems.simulation import compiled, routes
from systems.simulation.routes import base, choose, cvode, registry, solve_ivp

from .conftest import scaled_difference

# Samples, not steps: these tests compare with python-control's own
# response, which interpolates its inputs linearly.
TIMEPTS, V = systems.setpoint_steps([1.0, 0.5], hold=1.0)
V = np.asarray(V)
TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}
HALF = {key: systems.NOMINAL_PLANT[key] / 2 for key in ('a1', 'a2', 'b0')}

needs_numba = pytest.mark.skipif(
    compiled.unavailable() is not None,
    reason=f"compiled path unavailable: {compiled.unavailable()}")
needs_cvode = pytest.mark.skipif(
    cvode.CVODE.missing() is not None,
    reason=f"CVODE unavailable: {cvode.CVODE.missing()}")

#: Each route, the arguments of `simulate` that ask for it, its skip.
ASKED = {'CVODE': ({'solve_ivp_method': 'CVODE'}, needs_cvode),
         'odeint': ({'solve_ivp_method': 'odeint'}, needs_numba),
         'solve_ivp': ({'path': 'numpy'}, ()),
         'python-control': ({'path': 'python-control'}, ())}


@pytest.fixture
def fresh_warnings(monkeypatch):
    """The once-per-process warnings as in a new process."""
    monkeypatch.setattr(base, '_warned', set())


@pytest.fixture
def sundials_hidden(monkeypatch, fresh_warnings):
    monkeypatch.setenv(cvode.ENVIRONMENT, '0')


def test_the_registry_has_the_four_routes_from_the_fastest():
    assert [(r.name, r.path) for r in routes.REGISTRY] == [
        ('CVODE', 'compiled'), ('odeint', 'compiled'),
        ('solve_ivp', 'numpy'), ('python-control', 'python-control')]
    assert all(isinstance(r, routes.Route) for r in routes.REGISTRY)
    assert routes.claimed() == {'CVODE', 'odeint'}
    assert routes.named('odeint') is routes.REGISTRY[1]
    with pytest.raises(ValueError, match="no route is called 'LSODA'"):
        routes.named('LSODA')


@pytest.mark.parametrize('name', [pytest.param(name, marks=mark)
                                  for name, (_, mark) in ASKED.items()])
def test_each_route_gives_python_controls_response(name):
    loop = systems.adaptive_loop()
    asked, _ = ASKED[name]
    assert choose(loop, asked.get('solve_ivp_method'),
                                asked.get('path', 'auto')).route is \
        routes.named(name)
    resp = systems.simulate(loop, TIMEPTS, V, estimates=HALF, **asked)
    reference = ct.input_output_response(
        loop, TIMEPTS, V, systems.initial_state(loop, HALF),
        solve_ivp_method='LSODA', solve_ivp_kwargs=TOLERANCES)
    assert resp.state_labels == reference.state_labels
    assert scaled_difference(reference.y, resp.y) <= 1e-6
    assert scaled_difference(reference.x, resp.x) <= 1e-6


def test_lsoda_stays_solve_ivps_lsoda():
    route = choose(systems.pid_loop(), 'LSODA')
    assert (route.path, route.method, route.route.name) == (
        'numpy', 'LSODA', 'solve_ivp')


@needs_numba
def test_without_sundials_the_compiled_lsoda_route_runs_and_warns_once(
        sundials_hidden):
    loop = systems.adaptive_loop()
    with pytest.warns(routes.SlowerRouteWarning) as caught:
        first = systems.simulate(loop, TIMEPTS, V, estimates=HALF)
        systems.simulate(systems.pid_loop(), TIMEPTS, V)
    assert len(caught) == 1
    message = str(caught[0].message)
    assert 'SUNDIALS' in message and cvode.ENVIRONMENT in message
    assert "odeint route" in message
    route = choose(loop, warn=False)
    assert (route.path, route.method) == ('compiled', 'odeint')
    reference = systems.simulate(loop, TIMEPTS, V, estimates=HALF,
                                 path='numpy')
    assert scaled_difference(reference.y, first.y) <= 1e-6
    with pytest.raises(ValueError, match='SUNDIALS'):
        choose(loop, 'CVODE')


@needs_numba
def test_a_missing_numba_warns_naming_it(monkeypatch, fresh_warnings):
    monkeypatch.setattr(compiled, '_checked', True)
    monkeypatch.setattr(compiled, '_reason',
                        "ModuleNotFoundError: No module named 'numba'")
    with pytest.warns(routes.SlowerRouteWarning, match='pip install numba'):
        route = choose(systems.adaptive_loop())
    assert route.path == 'numpy'
    # A loop that allows no compiled route is not slowed by numba's lack.
    base._warned.clear()
    with warnings.catch_warnings():
        warnings.simplefilter('error', routes.SlowerRouteWarning)
        choose(systems.pid_loop(
            sensor=blocks.angle_sensor(noise_std=1e-3)))


def test_switching_the_compiled_path_off_is_not_warned(monkeypatch,
                                                      fresh_warnings):
    monkeypatch.setenv(compiled.ENVIRONMENT, '0')
    with warnings.catch_warnings():
        warnings.simplefilter('error', routes.SlowerRouteWarning)
        assert choose(systems.adaptive_loop()).path == 'numpy'
    status = routes.status()
    assert (status.route, status.path) == ('solve_ivp', 'numpy')
    assert all(gap.on_purpose for gap in status.missing.values())


@needs_cvode
def test_status_names_the_route_and_why(monkeypatch):
    status = routes.status()
    assert (status.route, status.path, status.missing) == (
        'CVODE', 'compiled', {})
    monkeypatch.setenv(cvode.ENVIRONMENT, 'off')
    status = routes.status()
    assert (status.route, status.path) == ('odeint', 'compiled')
    assert list(status.missing) == ['CVODE']
    assert 'SUNDIALS' in str(status) and 'odeint' in str(status)


def _status_from_the_registry():
    """The route a kernel loop takes, read from the registry's routes."""
    lacking = {}
    for route in registry.REGISTRY:
        gap = route.missing()
        if gap is None:
            return route.name, route.path, lacking
        lacking[route.name] = gap
    raise AssertionError('no route runs')


@pytest.mark.parametrize('switches', [{}, {cvode.ENVIRONMENT: '0'},
                                      {compiled.ENVIRONMENT: '0'}])
def test_status_is_what_the_registry_says(monkeypatch, switches):
    for name, value in switches.items():
        monkeypatch.setenv(name, value)
    status = routes.status()
    assert (status.route, status.path, status.missing) == \
        _status_from_the_registry()
    assert routes.status(load=False).route == status.route


def test_the_version_says_which_route_runs(capsys):
    from systems import cli
    with pytest.raises(SystemExit):
        cli.main(['--version'])
    assert f"{routes.status()}" in capsys.readouterr().out.replace(
        '\n', ' ')


@pytest.mark.parametrize('name', [pytest.param(name, marks=mark)
                                  for name, (_, mark) in ASKED.items()])
@pytest.mark.parametrize('options, option', [
    ({'atol': 0}, 'atol'), ({'atol': -1e-9}, 'atol'),
    ({'atol': np.nan}, 'atol'), ({'atol': [1e-9, 1e-9]}, 'atol'),
    ({'atol': 'small'}, 'atol'), ({'rtol': 0.0}, 'rtol'),
    ({'rtol': np.inf}, 'rtol'), ({'max_step': -1.0}, 'max_step'),
    ({'first_step': 0.0}, 'first_step')])
def test_tolerances_no_solver_honours_are_refused_by_name(name, options,
                                                          option):
    asked, _ = ASKED[name]
    with pytest.raises(ValueError, match=rf"solve_ivp_kwargs\['{option}'\]"):
        systems.simulate(systems.pid_loop(), TIMEPTS, V,
                         solve_ivp_kwargs=options, **asked)


def test_one_atol_per_state_is_taken_off_the_compiled_path():
    loop = systems.pid_loop()
    resp = systems.simulate(loop, TIMEPTS, V, path='numpy',
                            solve_ivp_kwargs={'atol': [1e-10] *
                                              loop.nstates})
    assert resp.success
    with pytest.raises(ValueError, match=r"\['atol'\].*one per state"):
        systems.simulate(loop, TIMEPTS, V, path='numpy',
                         solve_ivp_kwargs={'atol': [1e-10] * 2})


@needs_numba
def test_odeint_refuses_options_it_lacks_by_name():
    with pytest.raises(ValueError, match=r"\['events'\].*odeint"):
        systems.simulate(systems.pid_loop(), TIMEPTS, V,
                         solve_ivp_method='odeint',
                         solve_ivp_kwargs={'events': lambda t, x: 1.0})


@needs_numba
def test_odeint_reports_a_divergence_at_the_first_output_point_past():
    """The guard judges odeint's states at the output points: the report
    is at the first point past the bound, the one before is within."""
    loop = systems.pid_loop()
    bound = 0.5
    reference = systems.simulate(loop, TIMEPTS, V, path='numpy')
    theta = reference.states['arm_theta']
    k = int(np.flatnonzero(np.abs(theta) > bound)[0])
    with pytest.raises(systems.DivergenceError, match='arm_theta') as info:
        systems.simulate(loop, TIMEPTS, V, solve_ivp_method='odeint',
                         state_bounds={'arm_theta': bound})
    assert info.value.time == pytest.approx(TIMEPTS[k])


@needs_numba
def test_odeint_stops_a_run_past_its_step_budget():
    with pytest.raises(systems.DivergenceError, match='step budget'):
        systems.simulate(systems.adaptive_loop(), TIMEPTS, V,
                         estimates=HALF, solve_ivp_method='odeint',
                         step_budget=50)


def _inverse(t, yr, theta, K):
    return (K / (yr - theta),)          # divides by zero where theta = yr


@needs_numba
def test_odeint_fails_a_kernel_that_gives_no_number_by_name():
    block = blocks.Block(blocks.Kernel(params=('K',), output=_inverse),
                         inputs=['yr', 'theta'], outputs=['i_ref'],
                         params={'K': 0.5}, name='broken')
    loop = systems.closed_loop(block)
    timepts, v = systems.setpoint_steps([0.0, 0.4], hold=1.0)
    with pytest.raises(systems.SimulationError, match='not finite'):
        systems.simulate(loop, timepts, v, solve_ivp_method='odeint')


class _Radau(routes.Route):
    """A fifth route, as a newcomer adds one: a subclass in a file of its
    own and a line in the registry (here: solve_ivp's Radau, asked for by
    name only)."""

    name = 'radau'
    path = 'numpy'

    def asked_by(self, method, claimed=()):
        return method == self.name

    def method_of(self, method):
        return 'Radau'

    def prepare(self, loop):
        return solve_ivp.SOLVE_IVP.prepare(loop)

    def check_options(self, kwargs, nstates):
        return solve_ivp.SOLVE_IVP.check_options(kwargs, nstates)

    def run(self, runner, run, params, method, options):
        return solve_ivp.SOLVE_IVP.run(runner, run, params, method, options)


def test_a_fifth_route_is_one_class_and_one_registry_line(monkeypatch):
    fifth = _Radau()
    monkeypatch.setattr(registry, 'REGISTRY', (*registry.REGISTRY[:2], fifth,
                                               *registry.REGISTRY[2:]))
    assert choose(systems.pid_loop()).route is not fifth
    loop = systems.pid_loop()
    route = choose(loop, 'radau')
    assert (route.route, route.path, route.method) == (fifth, 'numpy',
                                                        'Radau')
    # 'radau' is claimed now: the other numpy route no longer takes it.
    assert choose(loop, 'LSODA').route is solve_ivp.SOLVE_IVP
    resp = systems.simulate(loop, TIMEPTS, V, solve_ivp_method='radau')
    reference = systems.simulate(loop, TIMEPTS, V, path='numpy')
    assert scaled_difference(reference.y, resp.y) <= 1e-6


#: Runs measured by `_counted` (a sweep of few runs measures in-process).
MEASURED = []


def _counted(resp):
    MEASURED.append(1)
    return {'theta_end': float(resp.outputs['theta'][-1])}


@needs_cvode
def test_records_of_two_solvers_on_one_path_have_their_own_keys(tmp_path):
    # CVODE and odeint agree only to their tolerance: a study resumed on
    # the other solver recomputes rather than reusing the first's records.
    MEASURED.clear()
    path = tmp_path / 'study.db'
    t, v = systems.setpoint_steps([1.0], hold=1.0)
    variants = [{}, {'pid_kp': 30.0}]
    for method in ('CVODE', 'odeint', 'CVODE'):
        systems.sweep({'pid': systems.pid_loop()}, variants, t, v,
                      solve_ivp_method=method, measure=_counted,
                      store=path, progress=False)
    assert len(MEASURED) == 4      # the third sweep resumes the first
