"""Loops that separate the causes of the adaptive loop's advantage.

On the nominal plant the adaptive loop beats the PID mostly because its
command contains the arm's dynamics along the reference (a model-based
feed-forward), which the PID lacks; adaptation is a second cause.  Each
loop here swaps one block, so that a comparison of four loops on the same
plants shows the causes apart:

* `systems.adaptive_loop`: the paper's law, estimates adapted;
* ``systems.adaptive_loop(adapt=False)``: the same law with adaptation
  switched off, estimates frozen at their initial values: the
  certainty-equivalence backstepping controller, i.e. what adaptation
  buys;
* `systems.pid_loop`: the linear baseline;
* `feedforward_pid_loop`: the PID plus the nominal model's current along
  the reference, i.e. what feed-forward buys.

`comparison_loops` builds the four.
"""

import blocks
from systems.loops.builders import (
    adaptive_loop,
    closed_loop,
    merged_overrides,
    pid_loop,
)
from systems.loops.parameters import NOMINAL_PLANT, pid_gains

__all__ = ['feedforward_pid_loop', 'comparison_loops', 'nominal_model',
           'COMPARISON_NAMES']

#: Names of the loops of `comparison_loops`, in order.
COMPARISON_NAMES = ('adaptive', 'frozen estimates', 'PID',
                    'PID + feed-forward')


def nominal_model(model=None):
    """The feed-forward's model ``a1n, a2n, b0n``.

    Parameters
    ----------
    model : dict, optional
        Overrides of ``a1n, a2n, b0n``; by default the nominal plant's
        ``a1, a2, b0`` (`NOMINAL_PLANT`), the model the PID is tuned on.

    Returns
    -------
    dict
    """
    defaults = {f'{key}n': NOMINAL_PLANT[key] for key in ('a1', 'a2', 'b0')}
    return merged_overrides('nominal model parameter', model, defaults)


def feedforward_pid_loop(ideal_current=False, *, plant=None, gains=None,
                         pid=None, model=None, sensor=None, digital=None,
                         name='feedforward_pid_loop'):
    """The PID baseline plus the nominal model's feed-forward current.

    The controller is `blocks.feedforward_pid_controller`: the PID of
    `systems.pid_loop` (same gains) plus ``(yr'' + a1n*yr' +
    a2n*sin(yr))/b0n`` from the reference model's outputs.

    Parameters
    ----------
    ideal_current : bool, optional
        Drive the arm by the command itself.
    plant : dict, optional
        Overrides of `NOMINAL_PLANT` for the true plant.
    gains : dict, optional
        Overrides of the reference-model and current-loop gains.
    pid : dict, optional
        Overrides of the PID gains (default `pid_gains` on the nominal
        model).
    model : dict, optional
        Overrides of the feed-forward's model (see `nominal_model`); a
        fixed model, whatever the true plant is.
    sensor : InputOutputSystem, optional
        Angle sensor between arm and controller; see `closed_loop`.
    digital : float or blocks.Digital, optional
        Run the controller and the reference model digitally (see
        `closed_loop`).
    name : str, optional
        Name of the closed loop.

    Returns
    -------
    InterconnectedSystem
        Input ``v``; the outputs of `closed_loop`; parameters of the loop
        blocks and the controller's ``pid_*`` and ``a1n, a2n, b0n``.
    """
    p = merged_overrides('PID gain', pid, pid_gains())
    controller = blocks.feedforward_pid_controller(**p,
                                                   **nominal_model(model))
    return closed_loop(controller, plant=plant, gains=gains,
                       ideal_current=ideal_current, sensor=sensor,
                       digital=digital, name=name)


def comparison_loops(ideal_current=False):
    """The four loops of `COMPARISON_NAMES`, without the monitor.

    Parameters
    ----------
    ideal_current : bool, optional
        All four with an ideal current (no motor, no PI loop).

    Returns
    -------
    dict
        `COMPARISON_NAMES` -> loop: the adaptive loop, the same law with
        frozen estimates, the PID and the PID with feed-forward.
    """
    loops = (adaptive_loop(ideal_current, monitor=False, name='adaptive'),
             adaptive_loop(ideal_current, adapt=False, monitor=False,
                           name='frozen'),
             pid_loop(ideal_current, name='pid'),
             feedforward_pid_loop(ideal_current, name='feedforward_pid'))
    return dict(zip(COMPARISON_NAMES, loops, strict=True))
