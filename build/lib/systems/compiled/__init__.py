"""The compiled path: a loop's kernels and its diagram, in numba.

A loop whose every block has a kernel (`blocks.Kernel`; all of the
toolbox's blocks but the angle sensor have one) runs here: its right-hand
side is generated from the interconnect (`codegen`), compiled by numba
together with the blocks' own kernel functions (the same functions
python-control calls through the blocks' thin wrappers: each equation is
written once), and integrated by one of the compiled routes of
`systems.routes`: SUNDIALS' CVODE (BDF, dense Newton, from
scikit-sundae's wheel) called from compiled code one step at a time with
the step check of `systems.simulate` after every step, or, where SUNDIALS
cannot be loaded, ODEPACK's LSODA (`scipy.integrate.odeint`) calling the
compiled functions, checked at the output points.  One run of the
adaptive loop takes a few milliseconds; compiling a loop structure takes
seconds once, and numba's cache keeps it across processes.

The compiled path is switched off by the environment variable
``INTERLACED_COMPILED=0``; SUNDIALS alone is hidden by
``INTERLACED_SUNDIALS=0`` (`systems.routes.cvode.ENVIRONMENT`).  Where
numba cannot be imported, `unavailable` says why and the toolbox runs on
the numpy fast path (`systems.fast`); `status` says which route runs and
why.
"""

import os
from typing import NamedTuple

import blocks

__all__ = ['unavailable', 'missing', 'status', 'Status', 'ENVIRONMENT',
           'compile_kernels', 'NotCompiledError', 'KernelCompileError',
           'clear_cache']

#: The environment variable that switches the compiled path off (``0``,
#: ``false``, ``no`` or ``off``).
ENVIRONMENT = 'INTERLACED_COMPILED'

_reason = None
_checked = False


def _switched_off():
    return os.environ.get(ENVIRONMENT, '1').strip().lower() in (
        '0', 'false', 'no', 'off')


def unavailable():
    """Why the compiled path cannot run here, or None where it can.

    It needs numba (and its own switch, `ENVIRONMENT`, on); SUNDIALS is
    the concern of the CVODE route only (`systems.routes.cvode`).
    """
    global _reason, _checked
    if _switched_off():
        return f"switched off by {ENVIRONMENT}={os.environ[ENVIRONMENT]}"
    if not _checked:
        _checked = True
        try:
            import numba  # noqa: F401
        except ImportError as error:
            _reason = f"{type(error).__name__}: {error}"
    return _reason


def missing():
    """What the compiled path lacks here (`systems.routes.Missing`).

    None where it can run.  Switched off on purpose, it names no remedy
    but the switch.
    """
    from systems.routes.base import Missing
    reason = unavailable()
    if reason is None:
        return None
    if _switched_off():
        return Missing('the compiled path', reason, f"unset {ENVIRONMENT}",
                       on_purpose=True)
    return Missing('numba', reason, "pip install numba (wheels for "
                   "Linux, macOS and Windows)")


class Status(NamedTuple):
    """Which route `systems.simulate` takes here for a loop whose every
    block has a kernel, and why.

    Attributes
    ----------
    route : str
        The route's name in `systems.routes.REGISTRY` ('CVODE', 'odeint',
        'solve_ivp').
    path : str
        Its path ('compiled' or 'numpy').
    missing : dict
        Each faster route's name -> what it lacks here
        (`systems.routes.Missing`), fastest first; empty where the
        fastest route runs.
    """

    route: str
    path: str
    missing: dict

    def __str__(self):
        why = ''.join(f"; {name} lacks {gap}"
                      for name, gap in self.missing.items())
        return f"the {self.route} route ({self.path} path){why}"


def status():
    """The route this machine runs kernel loops on, and why (`Status`)."""
    from systems import routes
    lacking = {}
    for route in routes.REGISTRY:      # the numpy route lacks nothing
        gap = route.missing()
        if gap is None:
            break
        lacking[route.name] = gap
    return Status(route.name, route.path, lacking)


class NotCompiledError(Exception):
    """The compiled path does not apply to a loop; `reason` says why."""

    def __init__(self, reason):
        super().__init__(reason)
        self.reason = reason


class KernelCompileError(NotCompiledError, blocks.KernelError):
    """numba refused a block's kernel (`systems.compiled.failures`).

    Attributes
    ----------
    block, function : str
        The block and its kernel function (None where numba refused the
        loop and no kernel alone).
    reason : str
        numba's reason in a line (for display: its wording varies).
    remedy : str
        The way out.

    With ``path='auto'`` the loop runs on the numpy path instead, with a
    warning naming the block.
    """

    def __init__(self, block, function, reason, remedy):
        blocks.KernelError.__init__(self, block, function, reason, remedy)


class KernelReturnCompileError(KernelCompileError, blocks.KernelReturnError):
    """A kernel returns a tuple of another length than its block has
    outputs or states: on the compiled path numba refuses it, on the
    others `blocks.KernelReturnError` is raised (this error is both)."""


def clear_cache():
    """Empty the cache folder (`systems.compiled.cache.clear_cache`):
    generated modules and numba's cache of them; returns the count of
    files removed."""
    from .cache import clear_cache as clear
    return clear()


def compile_kernels(loop):
    """The loop's compiled form, `systems.compiled.loop.KernelLoop`.

    Raises
    ------
    NotCompiledError
        Where the compiled path cannot run here (`unavailable`), a block
        has no kernel, or the diagram has a cycle; ``reason`` says which.
    KernelCompileError
        Where numba refuses a kernel (a `NotCompiledError`).
    """
    reason = unavailable()
    if reason is not None:
        raise NotCompiledError(f"the compiled path is unavailable: {reason}")
    from .loop import compile_kernels as compile_
    return compile_(loop)
