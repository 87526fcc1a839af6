"""Kernels for numba: the blocks' own functions, compiled as they are.

A kernel (`blocks.Kernel`) is plain Python that numba compiles unchanged;
what it calls must be numba's too: numpy's elementwise functions and
arithmetic are, the helpers marked `blocks.jitable` are registered here
(``numba.extending.register_jitable``), and each kernel primitive
(`blocks.kernel.PRIMITIVES`, e.g. `blocks.saturate`) gets its scalar
implementation as numba's overload.  This happens once, before the first
loop is compiled, and again for helpers marked since.
"""

import hashlib
import inspect

from blocks.kernel import JITABLE, PRIMITIVES

__all__ = ['register', 'source_of', 'sources_digest']

_registered = set()


def register():
    """Make every `jitable` helper and primitive known to numba."""
    from numba.extending import overload, register_jitable
    for helper in JITABLE:
        if helper not in _registered:
            register_jitable(error_model='numpy')(helper)
            _registered.add(helper)
    for primitive, scalar in PRIMITIVES.items():
        if primitive not in _registered:
            signature = inspect.signature(primitive)
            # numba's overload wants the primitive's own argument names.
            names = ', '.join(signature.parameters)
            namespace = {'scalar': scalar}
            exec(f"def typer({names}):\n    return scalar\n", namespace)
            overload(primitive)(namespace['typer'])
            register_jitable(error_model='numpy')(scalar)
            _registered.add(primitive)


def source_of(function):
    """The source text of a function (its code object's if unavailable)."""
    try:
        return inspect.getsource(function)
    except (OSError, TypeError):
        code = function.__code__
        return repr((code.co_code, code.co_consts, code.co_names))


def sources_digest(functions):
    """A hash of the functions' sources, the helpers' and numba's version.

    Part of the compiled module's name: numba's cache does not notice
    when a function that a cached one calls has changed.
    """
    from importlib.metadata import version
    digest = hashlib.sha256(version('numba').encode())
    for function in [*functions, *JITABLE, *PRIMITIVES,
                     *PRIMITIVES.values()]:
        digest.update(source_of(function).encode())
    return digest.hexdigest()
