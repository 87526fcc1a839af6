"""The compiled path: a loop's kernels, its diagram and CVODE, in numba.

A loop whose every block has a kernel (`blocks.Kernel`; all of the
toolbox's blocks but the angle sensor have one) runs here: its right-hand
side is generated from the interconnect (`codegen`), compiled by numba
together with the blocks' own kernel functions (the same functions
python-control calls through the blocks' thin wrappers: each equation is
written once), and integrated by SUNDIALS' CVODE (BDF, dense Newton,
from scikit-sundae's wheel) called from compiled code, one step at a time
with the step check of `systems.simulate` after every step.  One run of
the adaptive loop takes a few milliseconds; compiling a loop structure
takes seconds once, and numba's cache keeps it across processes.

The compiled path offers one solver, ``'CVODE'``.  It is switched off by
the environment variable ``INTERLACED_COMPILED=0``; where numba or the
SUNDIALS libraries cannot be loaded, `unavailable` says why and the
toolbox runs on the numpy fast path (`systems.fast`).
"""

import os

__all__ = ['unavailable', 'ENVIRONMENT', 'SOLVER', 'compile_kernels',
           'NotCompiledError']

#: The environment variable that switches the compiled path off (``0``,
#: ``false``, ``no`` or ``off``).
ENVIRONMENT = 'INTERLACED_COMPILED'

#: The one solver of the compiled path.
SOLVER = 'CVODE'

_reason = None
_checked = False


def unavailable():
    """Why the compiled path cannot run here, or None where it can."""
    global _reason, _checked
    if os.environ.get(ENVIRONMENT, '1').strip().lower() in (
            '0', 'false', 'no', 'off'):
        return f"switched off by {ENVIRONMENT}={os.environ[ENVIRONMENT]}"
    if not _checked:
        _checked = True
        try:
            import numba  # noqa: F401

            from . import sundials
            sundials.load()
        except ImportError as error:
            _reason = f"{type(error).__name__}: {error}"
    return _reason


class NotCompiledError(Exception):
    """The compiled path does not apply to a loop; `reason` says why."""

    def __init__(self, reason):
        super().__init__(reason)
        self.reason = reason


def compile_kernels(loop):
    """The loop's compiled form, `systems.compiled.loop.KernelLoop`.

    Raises
    ------
    NotCompiledError
        Where the compiled path cannot run here (`unavailable`), a block
        has no kernel, or the diagram has a cycle; ``reason`` says which.
    """
    reason = unavailable()
    if reason is not None:
        raise NotCompiledError(f"the compiled path is unavailable: {reason}")
    from .loop import compile_kernels as compile_
    return compile_(loop)
