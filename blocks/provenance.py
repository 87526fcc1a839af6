"""Where a module's code comes from: the user's own, or installed.

`blocks.identity` follows the user's code (a kernel's or a measure's
helpers, constants and classes) to what it reads, and names installed
code (the standard library, packages under ``site-packages``) by its
distribution's version only.
"""

import functools
import importlib.metadata
import os
import site
import sys
import sysconfig

__all__ = ['is_user_module', 'module_version']


@functools.cache
def _installed_roots():
    """Folders of the standard library and of installed packages."""
    roots = set()
    for scheme_paths in (sysconfig.get_paths(), sysconfig.get_paths(
            vars={'base': sys.base_prefix, 'platbase': sys.base_prefix})):
        roots |= {scheme_paths[key] for key in (
            'stdlib', 'platstdlib', 'purelib', 'platlib') if key in
            scheme_paths}
    roots |= set(site.getsitepackages())
    if site.ENABLE_USER_SITE:
        roots.add(site.getusersitepackages())
    return tuple(os.path.join(os.path.realpath(root), '') for root in roots)


@functools.lru_cache(maxsize=4096)
def _user_file(name, path):
    return not (name.partition('.')[0] in sys.stdlib_module_names
                or _installed_path(path))


def _installed_path(path):
    path = os.path.realpath(path)
    parts = path.split(os.sep)
    return ('site-packages' in parts or 'dist-packages' in parts
            or path.startswith(_installed_roots()))


def is_user_module(module):
    """Whether a module is the user's (or the toolbox's) own code.

    False for the standard library (built in, or a file under its folder)
    and for installed packages (under ``site-packages``,
    ``dist-packages`` or the interpreter's package folders); True for any
    other file, and for a module without one (``__main__`` of a notebook,
    a namespace made by ``exec``).
    """
    name = getattr(module, '__name__', None) or ''
    path = getattr(module, '__file__', None)
    if path:
        return _user_file(name, path)
    if name.partition('.')[0] in sys.stdlib_module_names:
        return False
    paths = list(getattr(module, '__path__', None) or ())
    return not (paths and all(_installed_path(p) for p in paths))


@functools.cache
def _distributions():
    return importlib.metadata.packages_distributions()


@functools.cache
def module_version(name):
    """What names an installed module's code: its package's version (its
    ``__version__``, else its distributions'), Python's for the standard
    library."""
    top = (name or '').partition('.')[0]
    if top in sys.stdlib_module_names or top == 'builtins':
        return ['python', sys.version]
    given = getattr(sys.modules.get(top), '__version__', None)
    if isinstance(given, str):
        return [top, given]
    versions = []
    for distribution in _distributions().get(top, ()):
        try:
            versions.append([distribution,
                             importlib.metadata.version(distribution)])
        except importlib.metadata.PackageNotFoundError:
            pass
    return versions or [top, None]
