"""Every kind of user block, in a small loop: the fast path's answer is
python-control's.

Each case is simulated by `control.input_output_response` and by
`systems.simulation.numpy_path.numpy_loop(loop).simulate` with the same
arguments, with LSODA and with RK45; the responses agree to 1e-6 (each signal
scaled by max(1, its largest magnitude)).  No case falls back: the fast path
reads only what python-control reads (the interconnect and the blocks'
python-control functions) and what blocks declare.
"""

import functools
import sys
from cmath import sqrt
from typing import NamedTuple

import control as ct
import numpy as np
import pytest

import blocks
import systems
from systems.errors import FeedthroughError
from systems.simulation import diagram, numpy_path, probe

from .conftest import scaled_difference

TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}
TIMEPTS = np.linspace(0, 2, 41)


class Case(NamedTuple):
    """A loop and the arguments of its simulation."""

    loop: object
    timepts: np.ndarray
    inputs: object
    initial_state: object
    params: dict = None


# -- a first-order plant and controllers of every kind --------------------

def _plant_update(t, x, u, params):
    return [-params['a'] * x[0] - 0.1 * np.sin(x[0]) + params['b'] * u[0]]


def plant(name='plant'):
    return ct.nlsys(_plant_update, None, inputs=['u'], outputs=['y'],
                    states=['x'], params={'a': 1.0, 'b': 2.0}, name=name)


def servo(law, **kwargs):
    """``law`` (inputs r, y; output u) driving the plant; input r."""
    return Case(ct.interconnect([law, plant()], inputs=['r'],
                                outputs=['y', 'u'], name='servo', **kwargs),
                TIMEPTS, 1.0, 0.0)


def static_law(function, params=None):
    return ct.nlsys(None, function, inputs=['r', 'y'], outputs=['u'],
                    params={'kp': 3.0} if params is None else params,
                    name='law')


def _p_law(t, x, u, params):
    return [params['kp'] * (u[0] - u[1])]


def _gain_law(kp, t, x, u, params):
    return [kp * (u[0] - u[1])]


class Law:
    """A controller written as a class: object, methods of every kind."""

    limit = 0.4

    def __init__(self, kp):
        self.kp = kp

    def __call__(self, t, x, u, params):
        return [self.kp * (u[0] - u[1])]

    def clipped(self, t, x, u, params):
        # A clipping actuator: python-control gives y = 0.4*2/1.1 here.
        return [np.clip(self.kp * (u[0] - u[1]), -self.limit, self.limit)]

    @classmethod
    def of_class(cls, t, x, u, params):
        return [np.clip(3.0 * (u[0] - u[1]), -cls.limit, cls.limit)]

    @staticmethod
    def static(t, x, u, params):
        return [3.0 * (u[0] - u[1])]


def _inputs_of_caller():
    return sys._getframe(1).f_locals['u']


def _frame_law(t, x, u, params):
    signals = _inputs_of_caller()
    return [params['kp'] * (signals[0] - signals[1])]


def _args_law(*args):
    return [args[3]['kp'] * (args[2][0] - args[2][1])]


def _clamped_pi_update(t, x, u, params):
    return [u[0] - u[1] - 0.1 * x[0]]


def _clamped_pi_output(t, x, u, params):
    # Writes into its state: the integrator is clamped, in place, at each
    # evaluation (idempotent); the update then reads the clamped value.
    x[0] = min(max(x[0], -0.2), 0.2)
    return [params['kp'] * (u[0] - u[1]) + 0.5 * x[0]]


def clamp_case():
    law = ct.nlsys(_clamped_pi_update, _clamped_pi_output,
                   inputs=['r', 'y'], outputs=['u'], states=['z'],
                   params={'kp': 1.0}, name='law')
    return servo(law)


# -- sensors in the toolbox's PID loop: kernels and declarations ----------

def _lag_update(t, theta_meas, theta, tau):
    return ((theta - theta_meas) / tau,)


def _lag_fused(t, theta_meas, theta, tau):
    return (theta_meas,), ((theta - theta_meas) / tau,)


def lag_sensor(kernel, feedthrough=None):
    return blocks.Block(kernel, inputs=['theta'], outputs=['theta_meas'],
                        states=['theta_meas'], params={'tau': 0.02},
                        name='lag', feedthrough=feedthrough)


def pid_case(sensor):
    return Case(systems.pid_loop(ideal_current=True, sensor=sensor),
                np.linspace(0, 0.5, 26), 1.0, 0.0)


def plain_lag_with_a_fused_attribute():
    sensor = ct.nlsys(lambda t, x, u, p: [(u[0] - x[0]) / p['tau']], None,
                      inputs=['theta'], outputs=['theta_meas'],
                      states=['theta_meas'], params={'tau': 0.02}, name='lag')
    # Not part of any protocol: a wrong function the fast path must ignore.
    sensor.output_and_update = lambda t, x, u, p: ([0.0], [0.0])
    return pid_case(sensor)


# -- linear blocks, junctions, nesting, parameters, vectors ---------------

def linear_case(with_d):
    """A tf plant (no D), a PI (D: its proportional gain) or an integrator
    (no D) as ss, and a static nonlinearity between them."""
    tf_plant = ct.tf([2.0], [1.0, 1.0], inputs='u', outputs='y',
                     name='plant')
    D = [[1.5, -1.5]] if with_d else [[0.0, 0.0]]
    law = ct.ss([[0.0]], [[1.0, -1.0]], [[2.0]], D, inputs=['r', 'y'],
                outputs=['u_raw'], name='law')
    bend = ct.nlsys(None, lambda t, x, u, p: [np.tanh(u[0])],
                    inputs=['u_raw'], outputs=['u'], name='bend')
    return Case(ct.interconnect([law, bend, tf_plant], inputs=['r'],
                                outputs=['y', 'u'], name='linear'),
                TIMEPTS, 1.0, 0.0)


def junction_case():
    error = ct.summing_junction(inputs=['r', '-y'], output='e',
                                name='error')
    law = ct.nlsys(None, lambda t, x, u, p: [p['kp'] * u[0]], inputs=['e'],
                   outputs=['u'], params={'kp': 3.0}, name='law')
    return Case(ct.interconnect([error, law, plant()], inputs=['r'],
                                outputs=['y', 'e'], name='junction'),
                TIMEPTS, 1.0, 0.0)


def nested_case():
    law = static_law(_p_law, params={'kp': 3.0, 'a': 5.0})
    actuator = ct.nlsys(lambda t, x, u, p: [(u[0] - x[0]) / 0.05], None,
                        inputs=['u'], outputs=['v'], states=['w'],
                        name='actuator')
    inner = ct.interconnect([law, actuator], inputs=['r', 'y'],
                            outputs=['v'], name='controller')
    the_plant = ct.nlsys(_plant_update, None, inputs=['v'], outputs=['y'],
                         states=['x'], params={'a': 1.0, 'b': 2.0},
                         name='plant')
    # python-control merges 'a' of the law into the outer loop's params:
    # both blocks run with the last one's value, as here too.
    return Case(ct.interconnect([inner, the_plant], inputs=['r'],
                                outputs=['y'], name='nested'),
                TIMEPTS, 1.0, 0.0, {'kp': 2.0})


def params_case():
    law = static_law(_p_law)
    return servo(law, params={'kp': 4.0, 'a': 0.5})._replace(
        params={'kp': 2.0})


def _vector_plant(t, x, u, params):
    return [x[1], -x[0] - 0.5 * x[1] + u[0] + 0.2 * u[1]]


def _vector_law(t, x, u, params):
    reference, position = u[:2], u[2:]
    error = np.asarray(reference) - np.asarray(position)
    return [4.0 * error[0], 2.0 * error[1]]


def vector_case():
    plant2 = ct.nlsys(_vector_plant, None, inputs=2, outputs=2, states=2,
                      name='plant2')
    law = ct.nlsys(None, _vector_law, inputs=4, outputs=2, name='law2')
    loop = ct.interconnect(
        [law, plant2],
        connections=[['law2.u[2:4]', 'plant2.y[0:2]'],
                     ['plant2.u[0:2]', 'law2.y[0:2]']],
        inplist=['law2.u[0:2]'], inputs=['r0', 'r1'],
        outlist=['plant2.y[0:2]', 'law2.y[0:2]'],
        outputs=['q0', 'q1', 'f0', 'f1'], name='vectors')
    return Case(loop, TIMEPTS, np.vstack([np.ones(41), 0.5 * np.ones(41)]),
                [0.1, 0.0])


# -- python-control's steering example (examples/steering-gainsched.py) --

def _vehicle_update(t, x, u, params):
    wheelbase = params.get('wheelbase', 3.)
    phimax = params.get('maxsteer', 0.5)
    phi = np.clip(u[1], -phimax, phimax)
    return np.array([np.cos(x[2]) * u[0], np.sin(x[2]) * u[0],
                     (u[0] / wheelbase) * np.tan(phi)])


def _vehicle_output(t, x, u, params):
    return x


def _control_output(t, x, u, params):
    longpole = params.get('longpole', -2.)
    latpole1 = params.get('latpole1', -1 / 2 + sqrt(-7) / 2)
    latpole2 = params.get('latpole2', -1 / 2 - sqrt(-7) / 2)
    wheelbase = params.get('wheelbase', 3)
    ex, ey, etheta, vd, phid = u
    alpha1 = -np.real(latpole1 + latpole2)
    alpha2 = np.real(latpole1 * latpole2)
    v = -longpole * ex
    if vd != 0:
        phi = phid + (alpha1 * wheelbase) / vd * ey \
            + (alpha2 * wheelbase) / vd * etheta
    else:
        phi = phid
    return np.array([v, phi])


def _trajgen_output(t, x, u, params):
    vref, yref = u
    return np.array([vref * t, yref, 0, vref, 0])


def steering_case():
    vehicle = ct.NonlinearIOSystem(
        _vehicle_update, _vehicle_output, states=3, name='vehicle',
        inputs=('v', 'phi'), outputs=('x', 'y', 'theta'))
    controller = ct.NonlinearIOSystem(
        None, _control_output, name='controller',
        inputs=('ex', 'ey', 'etheta', 'vd', 'phid'), outputs=('v', 'phi'))
    trajgen = ct.NonlinearIOSystem(
        None, _trajgen_output, name='trajgen', inputs=('vref', 'yref'),
        outputs=('xd', 'yd', 'thetad', 'vd', 'phid'))
    steering = ct.InterconnectedSystem(
        (trajgen, controller, vehicle), name='steering',
        connections=(
            ('controller.ex', 'trajgen.xd', '-vehicle.x'),
            ('controller.ey', 'trajgen.yd', '-vehicle.y'),
            ('controller.etheta', 'trajgen.thetad', '-vehicle.theta'),
            ('controller.vd', 'trajgen.vd'),
            ('controller.phid', 'trajgen.phid'),
            ('vehicle.v', 'controller.v'),
            ('vehicle.phi', 'controller.phi')),
        inplist=['trajgen.vref', 'trajgen.yref'], inputs=['yref', 'vref'],
        outlist=['vehicle.x', 'vehicle.y', 'vehicle.theta', 'controller.v',
                 'controller.phi'],
        outputs=['x', 'y', 'theta', 'v', 'phi'])
    timepts = np.linspace(0, 1, 21)
    return Case(steering, timepts,
                [8 * np.ones(timepts.size), np.ones(timepts.size)], 0.0)


CASES = {
    'plain function': lambda: servo(static_law(_p_law)),
    'lambda': lambda: servo(static_law(
        lambda t, x, u, params: [params['kp'] * (u[0] - u[1])])),
    'functools.partial': lambda: servo(static_law(
        functools.partial(_gain_law, 3.0))),
    'callable object': lambda: servo(static_law(Law(3.0))),
    'bound method': lambda: servo(static_law(Law(3.0).clipped)),
    'classmethod': lambda: servo(static_law(Law.of_class)),
    'staticmethod': lambda: servo(static_law(Law.static)),
    "helper reading u from the caller's frame": lambda: servo(
        static_law(_frame_law)),
    'helper reading u from *args': lambda: servo(static_law(_args_law)),
    'block clamping its state in place': clamp_case,
    'kernel with output and update, no feedthrough': lambda: pid_case(
        lag_sensor(blocks.Kernel(params=('tau',), update=_lag_update))),
    'kernel with a fused output and update': lambda: pid_case(
        lag_sensor(blocks.Kernel(params=('tau',),
                                 output_and_update=_lag_fused))),
    # Its outputs do not read theta, its derivative does: the fused call
    # gives the outputs first (from zeros) and the derivative once theta
    # is known.
    'fused kernel declared without feedthrough': lambda: pid_case(
        lag_sensor(blocks.Kernel(params=('tau',),
                                 output_and_update=_lag_fused),
                   feedthrough=False)),
    'plain block carrying an output_and_update attribute':
        plain_lag_with_a_fused_attribute,
    'linear ss/tf without D': lambda: linear_case(with_d=False),
    'linear ss/tf with D': lambda: linear_case(with_d=True),
    'summing_junction': junction_case,
    'nested interconnect': nested_case,
    'params at interconnect and at simulation': params_case,
    'vector signals': vector_case,
    "python-control's steering example": steering_case,
}


@pytest.fixture(scope='module', params=list(CASES))
def case(request):
    return request.param, CASES[request.param]()


@pytest.mark.parametrize('method', ['LSODA', 'RK45'])
def test_the_fast_path_gives_python_controls_answer(case, method):
    name, (loop, timepts, inputs, x0, params) = case
    options = {'solve_ivp_method': method, 'solve_ivp_kwargs': TOLERANCES,
               'params': params}
    reference = ct.input_output_response(loop, timepts, inputs, x0,
                                         **options)
    resp = numpy_path.numpy_loop(loop).simulate(timepts, inputs, x0, **options)
    assert resp.output_labels == reference.output_labels
    assert resp.state_labels == reference.state_labels
    assert resp.params == reference.params
    np.testing.assert_array_equal(resp.t, reference.t)
    assert scaled_difference(reference.y, resp.y) <= 1e-6, name
    assert scaled_difference(reference.x, resp.x) <= 1e-6, name


def test_the_steering_example_is_a_cycle_swept_on_the_fast_path():
    loop = steering_case().loop
    compiled = numpy_path.numpy_loop(loop)
    # Its vehicle's output function returns the state; read
    # conservatively it has feedthrough, so controller and vehicle form a
    # cycle, which python-control's sweeps settle.
    assert compiled.cycles == [['controller', 'vehicle']]
    assert diagram.feedthrough_cycles(loop) == [['controller', 'vehicle']]


def test_a_clamp_acts_on_each_calls_copy_not_on_the_solvers_state():
    loop, timepts, inputs, x0, _ = clamp_case()
    resp = numpy_path.numpy_loop(loop).simulate(
        timepts, inputs, x0, solve_ivp_method='RK45',
        solve_ivp_kwargs=TOLERANCES)
    # The integrator state itself runs past the clamp that its block
    # applies to what it reads.
    assert resp.states['law_z'].max() > 0.3


def test_params_follow_python_controls_flat_merge():
    loop = params_case().loop
    compiled = numpy_path.numpy_loop(loop)
    law, the_plant = compiled.block_params({'kp': 2.0})
    # {**block.params, **loop.params, **simulation's}
    assert law == {'kp': 2.0, 'a': 0.5}
    assert the_plant == {'a': 0.5, 'b': 2.0, 'kp': 2.0}


def _reads_u_anyway(t, x, u, params):
    return [x[0] + 0.1 * u[0]]


def test_a_wrong_declaration_of_no_feedthrough_is_found_by_the_probe():
    sensor = blocks.Block(None, lambda t, x, u, p: [u[0] - x[0]],
                          _reads_u_anyway,
                          inputs=['theta'], outputs=['theta_meas'],
                          states=['s'], name='liar', feedthrough=False)
    case = pid_case(sensor)
    with pytest.raises(FeedthroughError, match="'liar'") as info:
        numpy_path.numpy_loop(case.loop).simulate(case.timepts, case.inputs,
                                              case.initial_state)
    assert info.value.block == 'liar'
    assert 'feedthrough=' in str(info.value)
    with pytest.raises(FeedthroughError):
        probe.probe_feedthrough(case.loop, np.zeros(case.loop.nstates))
    # Declared truthfully, the same block runs and is not probed.
    honest = blocks.Block(None, sensor.updfcn, _reads_u_anyway,
                          inputs=['theta'],
                          outputs=['theta_meas'], states=['s'], name='liar',
                          feedthrough=True)
    probe.probe_feedthrough(pid_case(honest).loop,
                           np.zeros(case.loop.nstates))


class _OwnInternals(ct.NonlinearIOSystem):
    def _rhs(self, t, x, u):
        return -x


def test_a_block_with_its_own_internals_is_refused_naming_it():
    odd = _OwnInternals(lambda t, x, u, p: -x, None, inputs=['u'],
                        outputs=['y'], states=1, name='odd')
    loop = ct.interconnect([static_law(_p_law), odd], inputs=['r'],
                           connections=[['odd.u', 'law.u'],
                                        ['law.y', 'odd.y']],
                           outputs=['y'])
    with pytest.raises(systems.errors.RouteNotApplicableError, match="'odd'"):
        numpy_path.numpy_loop(loop)
