"""Checks of a loop: what it is, its blocks' parameters and their values.

One place for the rules that `closed_loop`, `check_loop`, `simulate` and
the sweeps apply to a loop and to parameter overrides for it: a
python-control system, no parameter clash between its blocks, every value
by its block's rule.  Each check names the culprit and the way out.  The
checks of a run's other arguments (time grid, inputs, bounds) are the
simulation's (`systems.simulation.arguments`).
"""

import control as ct

import blocks
from systems.errors import UnknownNameError

__all__ = ['check_loop', 'check_system', 'validate_params',
           'validate_variants']


def check_system(loop, name='loop'):
    """`loop` if it is a continuous-time python-control system, else raise.

    Raises
    ------
    TypeError
        For anything that is not a `control.NonlinearIOSystem` (a string,
        a name; a transfer function: ``ct.ss`` makes it one).
    ValueError
        For a discrete-time system.
    """
    if isinstance(loop, ct.TransferFunction):
        raise TypeError(
            f"{name} must be a python-control system with states (a loop "
            f"from systems.closed_loop(...), say), got the transfer "
            f"function '{loop.name}'; ct.ss(...) makes it a state-space "
            "system, and systems.closed_loop takes it as a controller")
    if not isinstance(loop, ct.NonlinearIOSystem):
        raise TypeError(
            f"{name} must be a python-control system (a loop from "
            f"systems.adaptive_loop(), pid_loop(), closed_loop() or "
            f"ct.interconnect), got {type(loop).__name__} {loop!r:.60}")
    if not ct.isctime(loop):
        raise ValueError(f"{name} '{loop.name}' is discrete time; the "
                         "simulations here integrate continuous time")
    return loop


def check_loop(loop):
    """Check a loop as `closed_loop` checks the loops it builds.

    For a user's own ``ct.interconnect``: its blocks may not have a
    parameter of the same name that they do not both declare shared, or
    share with different values (python-control keeps one value for all
    of them, silently), and every parameter value the loop holds must pass
    its block's rule.  `simulate` and `simulate_batch` apply it to every
    loop they run.

    Parameters
    ----------
    loop : NonlinearIOSystem
        Usually an `InterconnectedSystem`; a single block passes trivially.

    Returns
    -------
    NonlinearIOSystem
        `loop`, checked.

    Raises
    ------
    TypeError, ValueError
        As `check_system` for something that is not a continuous-time
        python-control system; for a parameter value its block refuses.
    blocks.ParameterClashError
        A `ValueError` naming the parameter and both blocks; the way out is
        `blocks.prefixed`.
    """
    check_system(loop)
    if isinstance(loop, ct.InterconnectedSystem):
        blocks.check_parameter_clashes(loop)
        validate_params(loop, loop.params)
    return loop


def validate_params(loop, params):
    """Check parameter overrides for `loop` as its blocks' factories would.

    Parameters
    ----------
    loop : InterconnectedSystem
        The loop the overrides are for.
    params : dict
        Parameter name to value.

    Raises
    ------
    UnknownNameError
        For a name that no block of the loop has (python-control would
        ignore it silently), listing the valid ones and suggesting the
        closest.
    ValueError, TypeError
        For a value that breaks the rule of a block that has the name
        (e.g. a gain that is not positive, ``Gamma`` not symmetric positive
        definite, ``b0 == 0``, anything not finite), naming the parameter.
    """
    if not isinstance(params, dict):
        raise TypeError(f"params must be a dict of parameter values by "
                        f"name, got {params!r:.60}")
    names = blocks.parameter_names(loop)
    unknown = sorted(set(params) - names)
    if unknown:
        raise UnknownNameError(f"parameter of loop '{loop.name}'", unknown,
                               names)
    leaves = blocks.leaf_blocks(loop.syslist) if isinstance(
        loop, ct.InterconnectedSystem) else [loop]
    for block in leaves:
        rules = blocks.declaration(block)
        for name in set(params) & set(block.params):
            rules.rule(name)(name, params[name])


def validate_variants(loop, variants, name=None):
    """`validate_params` for each variant, naming the culprit's index.

    Parameters
    ----------
    loop : InterconnectedSystem
    variants : sequence of dict
    name : str, optional
        The loop's name in messages (its system name by default).

    Raises
    ------
    UnknownNameError, ValueError, TypeError
        As `validate_params`, the message giving the variant's index and
        the loop.
    """
    name = loop.name if name is None else name
    for index, variant in enumerate(variants):
        try:
            validate_params(loop, variant)
        except UnknownNameError as error:
            raise UnknownNameError(
                f"parameter in variant {index} for loop '{name}'",
                error.unknown, blocks.parameter_names(loop)) from None
        except (ValueError, TypeError) as error:
            raise type(error)(f"variant {index} for loop '{name}': "
                              f"{error}") from None


