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
from systems.errors import SignalError, UnknownNameError, closest_names
from systems.loops.parameters import NOMINAL_GAINS, NOMINAL_PLANT, pid_gains

__all__ = ['closed_loop', 'adaptive_loop', 'pid_loop', 'MEASURED_SIGNALS',
           'merged_overrides', 'state_space']

#: Signals a controller may read, exactly: the loop's input ``v`` (the
#: desired angle), the reference model's outputs ``yr, yr_dot, yr_ddot``
#: and the two measurements, the arm angle ``theta`` (with a sensor, the
#: controller's blocks read its output ``theta_meas`` in its place) and
#: the armature current ``i`` (the ideal source's, with an ideal
#: current).  Not the speed ``omega``, the drive's voltage ``u`` or an
#: observing block's outputs.  Besides these, a controller's blocks read
#: each other's outputs (``i_ref`` included).
MEASURED_SIGNALS = ('v', 'yr', 'yr_dot', 'yr_ddot', 'theta', 'i')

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


def _digital(controller, reference, digital):
    """The controller's blocks and the reference model sampled as
    `digital` says (`blocks.Digital`); the block that outputs ``i_ref``
    carries the computation delay."""
    digital = blocks.Digital.of(digital)

    def made(block):
        if blocks.is_sampled(block):
            return [block]
        delay = digital.delay and 'i_ref' in block.output_labels
        out = blocks.sampled(block, digital.period, method=digital.method,
                             phase=digital.phase, delay=delay)
        return out if isinstance(out, list) else [out]

    return ([b for block in controller for b in made(block)],
            made(reference))


def _check_signals(controller, others, measured):
    """Refuse a signal read that no block produces, or produced twice.

    `controller` blocks may read `measured` signals and each other's
    outputs; the `others` (reference, plant, sensor, observers) any
    signal.  python-control would read zero for the first (with a
    warning) and add the two outputs of the second, silently.
    """
    producer = {'v': 'the loop input'}
    for block in [*others, *controller]:
        for signal in block.output_labels:
            if signal in producer:
                raise SignalError(
                    f"block '{block.name}' outputs {signal!r}, which "
                    f"{producer[signal]} already gives: python-control "
                    "would add the two, silently. Rename that output (a "
                    "controller outputs 'i_ref', the current command, "
                    "reading the measured signals "
                    f"{', '.join(measured)})", signal, block.name, measured)
            producer[signal] = f"block '{block.name}'"
    own = sorted({s for block in controller for s in block.output_labels})
    readers = [(block, [*measured, *own]) for block in controller] + \
        [(block, list(producer)) for block in others]
    for block, readable in readers:
        for signal in block.input_labels:
            if signal in readable:
                continue
            if signal in producer:
                where = f"{producer[signal]} gives it, but it is not measured"
            else:
                close = closest_names(signal, readable)
                where = "no block of the loop produces it" + (
                    f" (did you mean {' or '.join(map(repr, close))}?)"
                    if close else '')
            raise SignalError(
                f"block '{block.name}' reads {signal!r}: {where}; a "
                "controller may read the measured signals "
                f"{', '.join(measured)} and its own blocks' outputs",
                signal, block.name, measured)


def _reading_sensor(controller, sensor):
    """Copies of the controller blocks that read ``theta_meas``."""
    if list(sensor.input_labels) != ['theta'] or \
            list(sensor.output_labels) != ['theta_meas']:
        raise ValueError(
            f"sensor '{sensor.name}' must have the one input 'theta' and "
            f"the one output 'theta_meas', not {sensor.input_labels} -> "
            f"{sensor.output_labels}")
    renamed = []
    for block in controller:
        copy = block.copy(name=block.name)
        copy.set_inputs(['theta_meas' if label == 'theta' else label
                         for label in block.input_labels])
        renamed.append(copy)
    return renamed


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
        the method, the phase and a computation delay).  A controller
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
        that no block produces, and an output that another block (or the
        loop's input ``v``) already gives.
    blocks.ParameterClashError
        Two blocks with a parameter of the same name (see
        `systems.check_loop`).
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
    produced = {label for block in controller for label in block.output_labels}
    if 'i_ref' not in produced:
        raise ValueError("the controller blocks must output 'i_ref', "
                         "the current command")
    if sensor is not None:
        sensor = state_space(sensor)
        measured = (*MEASURED_SIGNALS, 'theta_meas')
        reading = _reading_sensor(controller, sensor)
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
        reading, reference = _digital(reading, reference[0], digital)
    loop_outputs += [s for s in outputs if s not in loop_outputs]
    sensing = [] if sensor is None else [sensor]
    _check_signals(reading, [*reference, *plant_blocks, *sensing,
                             *extra_blocks], measured)
    parts = [*reference, *reading, *plant_blocks, *sensing, *extra_blocks]
    blocks.check_parameter_clashes(parts)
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
