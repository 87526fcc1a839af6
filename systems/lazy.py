"""Names and modules read as attributes, imported when first read.

A package's ``__getattr__ = lazy.attributes(__name__)`` makes
``systems.widgets`` or ``systems.studies.paper`` work without importing
them by hand, and keeps ``import systems`` from loading what a session
may never use (matplotlib's pyplot, the studies).
"""

import importlib
import importlib.util

__all__ = ['attributes']


def attributes(package):
    """A module ``__getattr__`` for `package` that imports its modules."""

    def module_getattr(name):
        if not name.startswith('_'):
            try:
                found = importlib.util.find_spec(f'{package}.{name}')
            except ModuleNotFoundError:
                found = None
            if found is not None:
                return importlib.import_module(f'{package}.{name}')
        raise AttributeError(f"module {package!r} has no attribute "
                             f"{name!r}")

    return module_getattr


def face(package, names):
    """``(__getattr__, __dir__)`` of a lazy face (SPEC 1).

    `names` maps each module to the public names the face takes from it;
    a name is imported when first read (and kept as the package's
    attribute); any other name is read as a module of the package
    (`attributes`).
    """
    where = {name: module for module, owned in names.items()
             for name in owned}
    modules = attributes(package)
    namespace = importlib.import_module(package).__dict__

    def face_getattr(name):
        module = where.get(name)
        if module is None:
            return modules(name)
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def face_dir():
        return sorted({*namespace, *where})

    return face_getattr, face_dir
