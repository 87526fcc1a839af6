"""Closed loops: any current-command controller around the same plant.

The plant is the arm of eq. (11) driven through the motor and the PI
current loop of eq. (17), or, with ``ideal_current=True``, driven by the
current command itself (the design's assumption).  A controller is one or
more blocks that read some of ``v, yr, yr_dot, yr_ddot, theta, i`` and
output ``i_ref``; `closed_loop` wires everything by signal name.  Any
kind of python-control system serves as a block: a `blocks.Block`, a
``ct.nlsys``, a ``ct.ss``, a ``ct.summing_junction``, an interconnect of
them, or a ``ct.tf`` (SISO or MIMO), which becomes a state-space system
here (`state_space`).
"""


import control as ct
import numpy as np

import blocks
from systems.errors import SignalError, UnknownNameError
from systems.loops.digital import digital_blocks
from systems.loops.parameters import NOMINAL_GAINS, NOMINAL_PLANT, pid_gains
from systems.loops.wiring import (
    MEASURED_SIGNALS,
    check_command,
    check_signals,
    reading_sensor,
)

__all__ = ['closed_loop', 'adaptive_loop', 'pid_loop', 'MEASURED_SIGNALS',
           'merged_overrides', 'state_space']

_PLANT_KEYS = ('a1', 'a2', 'b0', 'a3', 'a4', 'a5')
_DRIVE_GAINS = ('lam1', 'lam2', 'kp', 'Ti', 'u_max')
_LOOP_OUTPUTS = ['theta', 'omega', 'yr', 'yr_dot', 'yr_ddot', 'i_ref', 'i',
                 'u']


def merged_overrides(what, overrides, defaults):
    """`defaults` updated with `overrides`, refusing names it does not have."""
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(defaults))
    if unknown:
        raise UnknownNameError(what, unknown, defaults)
    return {**defaults, **overrides}


def state_space(block):
    """`block` as a system an interconnect takes: a transfer function
    realized in state space, signal and block names kept; others as is.

    python-control realizes a MIMO transfer function only with Slycot;
    without it, each entry is realized on its own (``ct.ss``) and the
    entries are stacked: the same input-output map (not minimal).
    """
    if not isinstance(block, ct.TransferFunction):
        return block
    names = dict(inputs=block.input_labels, outputs=block.output_labels,
                 name=block.name)
    try:
        return ct.ss(block, **names)
    except ct.ControlMIMONotImplemented:
        pass
    entries = [[ct.ss(block[i, j]) for j in range(block.ninputs)]
               for i in range(block.noutputs)]
    sizes = [e.nstates for row in entries for e in row]
    n, at = sum(sizes), np.cumsum([0, *sizes])
    a, b = np.zeros((n, n)), np.zeros((n, block.ninputs))
    c = np.zeros((block.noutputs, n))
    d = np.zeros((block.noutputs, block.ninputs))
    for i, row in enumerate(entries):
        for j, entry in enumerate(row):
            k = i * block.ninputs + j
            states = slice(at[k], at[k + 1])
            a[states, states], b[states, j] = entry.A, entry.B[:, 0]
            c[i, states], d[i, j] = entry.C[0], entry.D[0, 0]
    return ct.ss(a, b, c, d, block.dt, **names)


def _as_block_list(blocks_, what='controller blocks'):
    """The blocks as an interconnect takes them: transfer functions in
    state space, python-control's discrete systems sampled at their own
    period (`blocks.sampled`: python-control refuses to interconnect two
    timebases)."""
    if isinstance(blocks_, ct.InputOutputSystem):
        blocks_ = [blocks_]
    if isinstance(blocks_, str):
        blocks_ = [blocks_]
    blocks_ = list(blocks_)
    for block in blocks_:
        if not isinstance(block, ct.InputOutputSystem):
            raise TypeError(f"{what} must be python-control systems, got "
                            f"{block!r:.60}")
    return [blocks.sampled(block) if ct.isdtime(block, strict=True)
            else state_space(block) for block in blocks_]


def closed_loop(controller, *, plant=None, gains=None, ideal_current=False,
                sensor=None, extra_blocks=(), outputs=(), digital=None,
                name='closed_loop'):
    """Assemble a controller with the reference model and the plant.

    Parameters
    ----------
    controller : InputOutputSystem or list of them
        Blocks that together output ``i_ref`` from signals of
        `MEASURED_SIGNALS` (and their own internal signals): any kind of
        python-control system (a transfer function, SISO or MIMO, is
        realized by `state_space`).  They may not read ``omega``: the
        speed is not measured.
    plant : dict, optional
        Overrides of `NOMINAL_PLANT` (``a1, a2, b0, a3, a4, a5``).
    gains : dict, optional
        Overrides of the reference-model and current-loop gains of
        `NOMINAL_GAINS` (``lam1, lam2, kp, Ti, u_max``).
    ideal_current : bool, optional
        Drive the arm by ``i_ref`` directly (no motor, no PI loop, no
        voltage ``u``).
    sensor : InputOutputSystem, optional
        An angle sensor with input ``theta`` (the true angle) and output
        ``theta_meas``.  The controller blocks then read ``theta_meas`` in
        place of ``theta`` (they are copied with that input renamed); the
        loop outputs both.
    extra_blocks : list of InputOutputSystem, optional
        Blocks that observe the loop without acting on it (a monitor); they
        may read any signal.
    outputs : list of str, optional
        Signals to expose besides ``theta, omega, yr, yr_dot, yr_ddot,
        i_ref, i`` and ``u``.
    digital : float or blocks.Digital, optional
        Run the controller digitally: its blocks and the reference model
        `blocks.sampled` at this period (a `blocks.Digital` also gives
        the method, the phase and a computation delay: then the block
        that outputs ``i_ref`` outputs ``i_ref_computed``, and a
        `computation_delay` block applies it one period later).  A controller
        block that is discrete already (``ct.c2d(...)``, ``ct.nlsys(...,
        dt=T)``) is sampled at its own period in any case.
    name : str, optional
        Name of the closed loop.

    Returns
    -------
    InterconnectedSystem
        Input ``v`` [rad] (the desired angle); outputs ``theta`` [rad],
        ``omega`` [rad/s], ``yr, yr_dot, yr_ddot``, ``i_ref`` and ``i``
        [A], ``u`` [V] (not with an ideal current) and `outputs`.

    Raises
    ------
    SignalError
        A `ValueError` naming the signal, the block and the measured
        signals: for a controller input that no block produces, or that
        is not measured (``omega``, ``u``), an observing block's input
        that no block produces, an output that another block (or the
        loop's input ``v``) already gives, and controller blocks none of
        which outputs ``i_ref`` (saying what they output: ``y[0]`` for a
        ``ct.ss`` or ``ct.tf`` whose signals were not named, and how to
        name them).
    blocks.BlockNameError
        Two blocks of the same name (the controller's, or one of the
        toolbox's: ``'arm'``, ``'current_pi'``, ...), named once.
    blocks.ParameterClashError
        Two blocks with a parameter of the same name (see
        `systems.check_loop`); the hint says to prefix your own block
        (`blocks.prefixed`).
    """
    controller = _as_block_list(controller)
    extra_blocks = _as_block_list(extra_blocks, 'extra blocks')
    if sensor is not None and not isinstance(sensor, ct.InputOutputSystem):
        raise TypeError(f"sensor must be a python-control system, got "
                        f"{sensor!r:.60}")
    for block in controller:
        if 'omega' in block.input_labels:
            raise SignalError(
                f"controller block '{block.name}' reads 'omega': the arm's "
                "speed is not measured; a controller may read "
                f"{', '.join(MEASURED_SIGNALS)}", 'omega', block.name,
                MEASURED_SIGNALS)
    check_command(controller)
    if sensor is not None:
        sensor = state_space(sensor)
        measured = (*MEASURED_SIGNALS, 'theta_meas')
        reading = reading_sensor(controller, sensor)
        outputs = ['theta_meas', *outputs]
    else:
        measured, reading = MEASURED_SIGNALS, controller
    plant = merged_overrides('plant parameter', plant, NOMINAL_PLANT)
    drive_gains = {k: NOMINAL_GAINS[k] for k in _DRIVE_GAINS}
    gains = merged_overrides('loop gain', gains, drive_gains)

    plant_blocks = [blocks.arm(plant['a1'], plant['a2'], plant['b0'])]
    if ideal_current:
        plant_blocks.append(blocks.ideal_current_source())
        loop_outputs = [s for s in _LOOP_OUTPUTS if s != 'u']
    else:
        plant_blocks += [
            blocks.motor(plant['a3'], plant['a4'], plant['a5']),
            blocks.pi_current_controller(gains['kp'], gains['Ti'],
                                         gains['u_max'])]
        loop_outputs = list(_LOOP_OUTPUTS)
    reference = [blocks.reference_model(gains['lam1'], gains['lam2'])]
    if digital is not None:
        reading, reference = digital_blocks(reading, reference[0], digital)
    loop_outputs += [s for s in outputs if s not in loop_outputs]
    sensing = [] if sensor is None else [sensor]
    parts = [*reference, *reading, *plant_blocks, *sensing, *extra_blocks]
    blocks.check_block_names(parts)
    check_signals(reading, [*reference, *plant_blocks, *sensing,
                             *extra_blocks], measured)
    blocks.check_parameter_clashes(
        parts, fixed=[b.name for b in [*reference, *plant_blocks]])
    # params={}: each block keeps its own parameters (python-control would
    # otherwise merge them into one dict, the last block winning a name).
    return ct.interconnect(parts, inputs=['v'], outputs=loop_outputs,
                           params={}, name=name)


def adaptive_loop(ideal_current=False, *, plant=None, gains=None,
                  sensor=None, adapt=True, monitor=None, digital=None,
                  name='adaptive_loop'):
    """The paper's adaptive loop: law (13)-(14), filters (15), model (16).

    Parameters
    ----------
    ideal_current : bool, optional
        Drive the arm by the command itself, as the design assumes; the
        Lyapunov identity then holds exactly.
    plant : dict, optional
        Overrides of `NOMINAL_PLANT` for the true plant.
    gains : dict, optional
        Overrides of `NOMINAL_GAINS`.
    sensor : InputOutputSystem, optional
        Angle sensor between arm and controller; see `closed_loop`.
    adapt : bool, optional
        True (the paper's law) adapts the estimates; False freezes them at
        their initial values: the certainty-equivalence backstepping
        controller (the law's parameter ``adapt``, which a simulation may
        also switch with ``params={'adapt': 0}``).
    monitor : bool, optional
        Include the teaching monitor (outputs ``eps1, eps2, z1, z2, V,
        dissipation_rate, dissipated``); it reads the true plant; the
        controller never does.  By default it is included when the law
        adapts and left out when it does not: ``V`` (V2) is a Lyapunov
        function of the adaptive loop only (its decrease
        ``dissipation_rate`` is bought by the update law), so with frozen
        estimates ``V + dissipated = V(0)`` no longer holds.  Asked for
        explicitly, it is included anyway: ``eps``, ``z1``, ``z2`` and
        ``V`` keep their definitions.
    digital : float or blocks.Digital, optional
        Run the law, its filters and the reference model digitally, at
        this sample period (see `closed_loop`); the monitor stays
        continuous (it observes).
    name : str, optional
        Name of the closed loop.

    Returns
    -------
    InterconnectedSystem
        Input ``v``; the outputs of `closed_loop`, the estimates
        ``a1_hat, a2_hat, b0_hat, p_hat`` and the monitor's outputs.
    """
    monitor = bool(adapt) if monitor is None else monitor
    g = merged_overrides('gain', gains, NOMINAL_GAINS)
    law_gains = {k: g[k] for k in ('c1', 'c2', 'k1', 'k2', 'd1', 'gamma_p',
                                   'Gamma')}
    controller = [
        blocks.kfilters(g['k1'], g['k2']),
        blocks.adaptive_law(**law_gains, sign_b0=g['sign_b0'],
                            adapt=adapt)]
    extra, outputs = [], list(blocks.ESTIMATE_SIGNALS)
    if monitor:
        truth = merged_overrides('plant parameter', plant, NOMINAL_PLANT)
        extra.append(blocks.lyapunov_monitor(
            truth['a1'], truth['a2'], truth['b0'], **law_gains))
        outputs += ['eps1', 'eps2', 'z1', 'z2', 'V', 'dissipation_rate',
                    'dissipated']
    return closed_loop(
        controller, plant=plant, ideal_current=ideal_current, sensor=sensor,
        gains={k: g[k] for k in _DRIVE_GAINS},
        extra_blocks=extra, outputs=outputs, digital=digital, name=name)


def pid_loop(ideal_current=False, *, plant=None, gains=None, pid=None,
             sensor=None, digital=None, name='pid_loop'):
    """The linear baseline: a PID position loop around the same plant.

    Parameters
    ----------
    ideal_current : bool, optional
        Drive the arm by the command itself.
    plant : dict, optional
        Overrides of `NOMINAL_PLANT` for the true plant.
    gains : dict, optional
        Overrides of the reference-model and current-loop gains.
    pid : dict, optional
        Overrides of the PID gains, which default to `pid_gains` on the
        nominal model (a fixed tuning, whatever the true plant is).
    sensor : InputOutputSystem, optional
        Angle sensor between arm and controller; see `closed_loop`.
    digital : float or blocks.Digital, optional
        Run the PID and the reference model digitally, at this sample
        period (see `closed_loop`).
    name : str, optional
        Name of the closed loop.

    Returns
    -------
    InterconnectedSystem
        Input ``v``; the outputs of `closed_loop`.
    """
    p = merged_overrides('PID gain', pid, pid_gains())
    return closed_loop(blocks.pid_position_controller(**p), plant=plant,
                       gains=gains, ideal_current=ideal_current,
                       sensor=sensor, digital=digital, name=name)
