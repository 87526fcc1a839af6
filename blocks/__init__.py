"""Subsystems of the DC-motor-driven single-link arm and its controllers.

Every factory returns a named `Block`, a ``control.NonlinearIOSystem``
whose signals connect by name in ``control.interconnect`` and which
declares what a simulation needs to know of it (`blocks.protocol`): its
direct feedthrough, parameter rules, state bounds, the parameters it
shares with other blocks on purpose, and its equations as a `Kernel`.
Equation numbers refer to the seed paper (Petrov and Darmonski, after
Kanellakopoulos, Krstic and Kokotovic's interlaced controller-observer
design).
"""

from ._interlaced import (
    ESTIMATE_SIGNALS,
    FILTER_SIGNALS,
    REFERENCE_SIGNALS,
    observer_p0,
)
from .adaptive_law import adaptive_law
from .angle_sensor import angle_sensor
from .arm import arm
from .current_controller import pi_current_controller
from .discrete import Sampling, sampling
from .feedforward_pid import feedforward_pid_controller
from .ideal_current import ideal_current_source
from .identity import KernelIdentityError
from .kernel import (
    GAIN_3X3,
    Expansion,
    Kernel,
    KernelError,
    KernelReturnError,
    jitable,
    saturate,
)
from .kfilters import kfilters
from .monitor import lyapunov_monitor
from .motor import motor
from .naming import (
    BlockNameError,
    ParameterCaseWarning,
    ParameterClashError,
    check_block_names,
    check_parameter_clashes,
    leaf_blocks,
    parameter_names,
    prefixed,
)
from .pid import pid_position_controller
from .protocol import Block, Declaration, SampledBlockError, declaration
from .reference_model import reference_model
from .sampled import Digital, is_sampled, sampled

__all__ = ['adaptive_law', 'angle_sensor', 'arm', 'ideal_current_source',
           'kfilters', 'lyapunov_monitor', 'motor', 'pi_current_controller',
           'pid_position_controller', 'feedforward_pid_controller',
           'reference_model',
           'ESTIMATE_SIGNALS', 'FILTER_SIGNALS', 'REFERENCE_SIGNALS',
           'observer_p0',
           'Block', 'Kernel', 'Expansion', 'Declaration', 'declaration',
           'jitable', 'saturate', 'GAIN_3X3', 'KernelError',
           'KernelIdentityError',
           'KernelReturnError',
           'ParameterClashError', 'ParameterCaseWarning', 'BlockNameError',
           'check_parameter_clashes', 'check_block_names', 'leaf_blocks',
           'parameter_names', 'prefixed', 'sampled', 'is_sampled', 'Sampling',
           'sampling', 'SampledBlockError', 'Digital']
