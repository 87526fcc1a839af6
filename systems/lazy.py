"""Names and modules read as attributes, imported when first read.

A package's ``__getattr__ = lazy.attributes(__name__)`` makes
``systems.widgets`` or ``systems.studies.paper`` work without importing
them by hand, and keeps ``import systems`` from loading what a session
may never use (matplotlib's pyplot, the studies).

`commands` lets ``python -m systems.verify`` run a command whose name is
a function of the face (``systems.verify`` stays the function).
"""

import importlib
import importlib.abc
import importlib.util
import sys

__all__ = ['attributes', 'face', 'commands']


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


class _Command(importlib.abc.MetaPathFinder, importlib.abc.InspectLoader):
    """Finds ``package.name`` for ``python -m`` only, as another module.

    `runpy` runs the code of the module it stands for as ``__main__``; an
    ``import package.name`` is refused (`ImportError`), so that the
    face's name stays the face's object (a module imported under it would
    replace it as the package's attribute).
    """

    def __init__(self, names):
        self.names = names

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in self.names:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def get_source(self, fullname):
        return self._target(fullname).loader.get_source(self.names[fullname])

    def get_code(self, fullname):
        return self._target(fullname).loader.get_code(self.names[fullname])

    def exec_module(self, module):
        name = module.__name__
        raise ImportError(
            f"{name} is a command, not a module: run it as python -m "
            f"{name}; its code is {self.names[name]}, and {name} is the "
            f"face's {name.rpartition('.')[2]}", name=name)

    def _target(self, fullname):
        return importlib.util.find_spec(self.names[fullname])


def commands(package, names):
    """Let ``python -m package.<name>`` run another module of the package.

    For a command named as one of the face's functions (``python -m
    systems.verify``): no module may bear the name, or importing it would
    replace the function (`face`).

    Parameters
    ----------
    package : str
        The package, ``'systems'``.
    names : dict
        Command name -> the module (dotted) whose ``__main__`` code it
        runs.
    """
    found = {f'{package}.{name}': module for name, module in names.items()}
    for finder in sys.meta_path:
        if isinstance(finder, _Command):
            finder.names.update(found)
            return
    sys.meta_path.append(_Command(found))
