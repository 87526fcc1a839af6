"""What a controller may read and must write: the loop builders' checks
of its signals, and its blocks reading a sensor.

python-control wires an interconnect by signal name and forgives what it
cannot wire: a signal nobody produces reads zero (with a warning), two
producers of one signal are added.  `check_command` and `check_signals`
refuse both before a loop is built, naming the block and the way out.
"""

import re

from systems.errors import SignalError, closest_names

__all__ = ['MEASURED_SIGNALS', 'check_command', 'check_signals',
           'reading_sensor']

#: Signals a controller may read, exactly: the loop's input ``v`` (the
#: desired angle), the reference model's outputs ``yr, yr_dot, yr_ddot``
#: and the two measurements, the arm angle ``theta`` (with a sensor, the
#: controller's blocks read its output ``theta_meas`` in its place) and
#: the armature current ``i`` (the ideal source's, with an ideal
#: current).  Not the speed ``omega``, the drive's voltage ``u`` or an
#: observing block's outputs.  Besides these, a controller's blocks read
#: each other's outputs (``i_ref`` included).
MEASURED_SIGNALS = ('v', 'yr', 'yr_dot', 'yr_ddot', 'theta', 'i')

#: python-control's names of the signals of a system left unnamed
#: (``ct.ss(A, B, C, D)``, ``ct.tf(num, den)``): ``u[0]``, ``y[0]``, ...
_UNNAMED = re.compile(r'[uy]\[\d+\]')

#: How to name a linear block's signals.
_NAME_THEM = ("name its signals, e.g. ct.ss(C, inputs='e', "
              "outputs='i_ref') or ct.tf(num, den, inputs='e', "
              "outputs='i_ref')")


def check_command(controller):
    """Refuse controller blocks none of which outputs ``i_ref``, saying
    what they output (python-control's ``y[0]`` of an unnamed block, and
    how to name it)."""
    if any('i_ref' in block.output_labels for block in controller):
        return
    given = '; '.join(
        f"block '{block.name}' outputs "
        f"{', '.join(map(repr, block.output_labels)) or 'nothing'}"
        for block in controller) or 'none is given'
    unnamed = [label for block in controller
               for label in block.output_labels if _UNNAMED.fullmatch(label)]
    hint = (f". {unnamed[0]!r} is python-control's name for an output that "
            f"was not named: {_NAME_THEM}" if unnamed else
            ": name the output that is the current command 'i_ref'")
    raise SignalError(
        f"the controller blocks must output 'i_ref', the current command, "
        f"and none does ({given}){hint}", 'i_ref',
        controller[0].name if controller else None, MEASURED_SIGNALS)


def check_signals(controller, others, measured):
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
            elif _UNNAMED.fullmatch(signal):
                where = ("no block of the loop produces it (it is python-"
                         "control's name for an input of a block whose "
                         f"inputs were not named: {_NAME_THEM})")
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


def reading_sensor(controller, sensor):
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
