"""The explorers of notebooks 01 to 04: one lesson's parameter each.

* `reference_speed_explorer` (notebook 01): the reference model's speed
  against the current peaks it takes;
* `payload_explorer` (notebook 02): the payload against both loops'
  response to a small step;
* `current_loop_explorer` (notebook 03): the current loop's ``kp``
  against the Lyapunov function V2 (which rises as the loop slows);
* `drive_limit_explorer` and `sensor_noise_explorer` (notebook 04): the
  drive's voltage limit and the angle sensor's noise.

Each slider's range is one where every run completes (see each
explorer's docstring for where it stops, and why).
"""

import numpy as np

from blocks import angle_sensor
from systems.analysis.metrics import metrics
from systems.loops.builders import adaptive_loop, pid_loop
from systems.loops.parameters import NOMINAL_PHYSICAL, plant_parameters
from systems.loops.scenarios import setpoint_steps
from systems.loops.signals import signal, signals_of
from systems.simulation.simulator import simulate
from systems.widgets.base import Slider, drawn_explorer, rescale, stacked_axes

__all__ = ['reference_speed_explorer', 'payload_explorer',
           'current_loop_explorer', 'drive_limit_explorer',
           'sensor_noise_explorer', 'NOISE_HOLD', 'NOISE_WINDOW']


def reference_speed_explorer():
    """Notebook 01: a faster reference model asks for larger currents.

    The adaptive loop (true estimates) on two moves, 1 and 2.5 rad, 2 s
    each; the slider sets the reference model's natural frequency ``w``
    (critically damped: ``lam1 = w^2``, ``lam2 = 2 w``; nominal 4 rad/s).
    """
    loop = adaptive_loop(monitor=False)
    timepts, v = setpoint_steps([1.0, 2.5], 2.0)
    fig, (angle, current) = stacked_axes(2, title='Reference model speed '
                                         'against the current it takes')
    angle.plot(timepts, v, ':', color='0.5', label='set-point $v$')
    yr, = angle.plot([], [], 'k--', linewidth=1, label='reference $y_r$')
    theta, = angle.plot([], [], label=r'arm angle $\theta$', alpha=0.8)
    i, = current.plot([], [], color='tab:red', label='armature current $i$')
    peak, = current.plot([], [], 'o', mfc='none', color='k',
                         label='peak current')
    angle.set_ylabel('angle [rad]')
    current.set_ylabel('current $i$ [A]')
    angle.legend(loc='best', fontsize='small')
    current.legend(loc='best', fontsize='small')

    def draw(w):
        resp = simulate(loop, timepts, v,
                        params={'lam1': w * w, 'lam2': 2 * w})
        _, o = signals_of(resp)
        yr.set_data(resp.time, o['yr'])
        theta.set_data(resp.time, o['theta'])
        i.set_data(resp.time, o['i'])
        k = int(np.argmax(np.abs(o['i'])))
        peak.set_data([resp.time[k]], [o['i'][k]])
        rescale(angle, current)
        current.set_title(f'reference model at {w:g} rad/s (settles in '
                          f'about {6 / w:.2g} s): peak current '
                          f'{abs(o["i"][k]):.1f} A', fontsize='medium')

    return drawn_explorer(fig, Slider('reference speed w [rad/s]', 1.0,
                                      12.0, 0.5, 4.0), draw)


def payload_explorer():
    """Notebook 02: both loops on a small step, for a payload factor.

    The PID keeps its nominal tuning and the adaptive loop starts from the
    nominal estimates; the slider sets the payload as a multiple of the
    nominal 0.434 kg.
    """
    loops = {'PID': pid_loop(), 'adaptive': adaptive_loop(monitor=False)}
    timepts, v = setpoint_steps([0.5, 0.0], 3.0)
    fig, (ax,) = stacked_axes(1, height=3.5)
    ax.plot(timepts, v, ':', color='0.5', label='set-point $v$')
    lines = {name: ax.plot([], [], label=name)[0] for name in loops}
    ax.set(ylabel=r'angle $\theta$ [rad]', ylim=(-0.3, 0.8),
           xlim=(timepts[0], timepts[-1]))
    ax.legend(loc='upper right')

    def draw(factor):
        plant = plant_parameters(M0=factor * NOMINAL_PHYSICAL['M0'])
        for name, loop in loops.items():
            resp = simulate(loop, timepts, v, params=plant)
            lines[name].set_data(resp.time, signal(resp, 'theta'))
        ax.set_title(f'small step, payload x{factor:g}')

    return drawn_explorer(fig, Slider('payload x', 0.0, 3.0, 0.25, 1.0),
                          draw)


def current_loop_explorer():
    """Notebook 03: the current loop's ``kp`` against V2's rise.

    The adaptive loop with its monitor, a 1 rad step for 8 s from the true
    estimates and at rest, so that V2(0) = 0: with an ideal current V2
    stays zero, and every rise comes from the current lagging its command
    (time constant ``L/kp``).
    """
    loop = adaptive_loop()
    timepts, v = setpoint_steps([1.0], 8.0)
    fig, (lyapunov, error) = stacked_axes(
        2, title='Current loop gain $k_p$ against the Lyapunov function '
        '$V_2$')
    V, = lyapunov.plot([], [], label='$V_2$ (0 with an ideal current)')
    e, = error.plot([], [], color='tab:purple',
                    label=r'tracking error $\theta - y_r$')
    lyapunov.set_yscale('log', nonpositive='mask')
    lyapunov.set_ylabel('$V_2$ (log scale)')
    error.set_ylabel(r'$\theta - y_r$ [rad]')
    lyapunov.legend(loc='best', fontsize='small')
    error.legend(loc='best', fontsize='small')

    def draw(kp):
        resp = simulate(loop, timepts, v, params={'kp': kp})
        _, o = signals_of(resp)
        V.set_data(resp.time, o['V'])
        e.set_data(resp.time, o['theta'] - o['yr'])
        rescale(lyapunov, error)
        lyapunov.set_title(
            f'kp = {kp:g} V/A (current loop time constant L/kp = '
            f'{1e3 * NOMINAL_PHYSICAL["L"] / kp:.3g} ms): largest V2 '
            f'{np.max(o["V"]):.2g}', fontsize='medium')

    return drawn_explorer(fig, Slider('current loop kp [V/A]', 1.5, 30.0,
                                      0.5, 25.0), draw)


def drive_limit_explorer():
    """Notebook 04: the drive's voltage limit, three times the payload.

    Both loops move 0 -> 2.5 rad and back (3 s each); the slider sets
    ``u_max``.  Below about 24 V the adaptive loop's voltage chatters on
    the limit and its run is stopped (its solver's steps collapse): the
    slider starts there.
    """
    loops = {'adaptive': adaptive_loop(monitor=False), 'PID': pid_loop()}
    heavy = plant_parameters(M0=3 * NOMINAL_PHYSICAL['M0'])
    timepts, v = setpoint_steps([2.5, 0.0], 3.0)
    fig, (error, voltage) = stacked_axes(2, title='Drive voltage limit, '
                                         'three times the payload')
    errors = {name: error.plot([], [], label=name)[0] for name in loops}
    voltages = {name: voltage.plot([], [], label=name, alpha=0.8)[0]
                for name in loops}
    limits = [voltage.axhline(0, color='tab:orange', linestyle='--',
                              linewidth=1.0, label=label)
              for label in ('drive limit $\\pm u_{max}$', None)]
    error.set_ylabel(r'$\theta - y_r$ [rad]')
    voltage.set_ylabel('voltage $u$ [V]')
    error.legend(loc='best', fontsize='small')
    voltage.legend(loc='best', fontsize='small')

    def draw(u_max):
        iae = {}
        for name, loop in loops.items():
            resp = simulate(loop, timepts, v, params={**heavy,
                                                      'u_max': u_max})
            _, o = signals_of(resp)
            errors[name].set_data(resp.time, o['theta'] - o['yr'])
            voltages[name].set_data(resp.time, o['u'])
            iae[name] = metrics(resp)['iae']
        for line, sign in zip(limits, (1, -1), strict=True):
            line.set_ydata([sign * u_max] * 2)
        rescale(error, voltage)
        voltage.set_ylim(-1.3 * u_max, 1.3 * u_max)
        error.set_title(f'u_max = {u_max:g} V: IAE ' + ', '.join(
            f'{name} {value:.3f} rad s' for name, value in iae.items()),
            fontsize='medium')

    return drawn_explorer(fig, Slider('drive limit u_max [V]', 24.0, 60.0,
                                      2.0, 24.0), draw)


#: The noise explorer's hold and the window it measures the command's
#: spread over [s]: the move to 1 rad has settled by then (without noise
#: the title reads 0.000 A for both loops), so the spread is the noise's.
NOISE_HOLD, NOISE_WINDOW = 3.5, (2.5, 3.5)


def sensor_noise_explorer():
    """Notebook 04: the angle sensor's noise in the current command.

    Both loops move to 1 rad and hold it behind `blocks.angle_sensor`
    (band-limited to 20 Hz, seed 0) for `NOISE_HOLD` s; the slider sets
    its standard deviation ``noise_std`` [rad].  The title gives the
    standard deviation of ``i_ref`` over `NOISE_WINDOW`, after the move
    has settled.
    """
    sensor = angle_sensor(noise_std=0.002, bandwidth=20.0, duration=10.0,
                          seed=0)
    loops = {'adaptive': adaptive_loop(monitor=False, sensor=sensor),
             'PID': pid_loop(sensor=sensor)}
    timepts = np.arange(0, NOISE_HOLD + 1e-9, 0.005)
    start, end = NOISE_WINDOW
    fig, axes = stacked_axes(2, title='Angle noise in the current command')
    commands = {name: ax.plot([], [], linewidth=0.8,
                              label=f'{name}: $i_{{ref}}$')[0]
                for ax, name in zip(axes, loops, strict=True)}
    for ax, name in zip(axes, loops, strict=True):
        ax.axvspan(start, end, color='0.92', zorder=0,
                   label='window of the std (move settled)')
        ax.set_ylabel(f'{name}: $i_{{ref}}$ [A]')
        ax.legend(loc='lower right', fontsize='small')

    def draw(noise_std):
        spread = {}
        for ax, (name, loop) in zip(axes, loops.items(), strict=True):
            resp = simulate(loop, timepts, 1.0,
                            params={'noise_std': noise_std})
            command = signal(resp, 'i_ref')
            commands[name].set_data(resp.time, command)
            settled = (resp.time >= start) & (resp.time <= end)
            spread[name] = np.std(command[settled])
            rescale(ax)
        axes[0].set_title(f'noise_std = {noise_std:g} rad; std of i_ref '
                          f'over {start:g}-{end:g} s (settled): '
                          + ', '.join(
                              f'{name} {value:.3f} A'
                              for name, value in spread.items()),
                          fontsize='medium')

    return drawn_explorer(fig, Slider('angle noise std [rad]', 0.0, 0.01,
                                      0.001, 0.002), draw)
