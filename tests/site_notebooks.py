"""The notebooks the documentation site executed, reused by the tests.

Building the site (``sphinx-build ... docs docs/_build/html``) runs
every notebook, as the notebook tests do; CI does both, one after the
other, on the same tree.  So that each notebook runs once, the site's
build stamps its executed notebooks with a digest of everything their
outputs follow from (`sources_digest`: the toolbox's code, the
notebooks, the versions of the libraries they run on, the toolbox's
``INTERLACED_*`` switches), and the tests take the site's copy only
where the stamp is today's digest (`site_copy`).  A change to any of
these after the build, a build that failed or was cut off, a notebook
edited while it ran: each leaves no stamp or another digest, and the
tests execute the notebook themselves.
"""

import hashlib
import importlib.metadata
import json
import os
import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent
#: Where the site's build (myst-nb) keeps the notebooks it executed.
EXECUTED = ROOT / 'docs' / '_build' / 'jupyter_execute'
#: The stamp the build writes beside them (JSON): `sources_digest` at its
#: start and end, where the two are equal, and the notebooks it executed
#: (an incremental build executes only those it re-reads).
STAMP = 'stamp.json'

#: What the notebooks' outputs follow from, besides the toolbox itself.
LIBRARIES = ('control', 'numpy', 'scipy', 'matplotlib', 'numba',
             'scikit-sundae', 'ipykernel', 'ipywidgets', 'pandas')
FOLDERS = ('blocks', 'systems', 'notebooks')
SUFFIXES = ('.py', '.ipynb')


def _version(name):
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def sources_digest(root=ROOT):
    """A SHA-256 of what the notebooks' outputs follow from: every
    ``.py`` and ``.ipynb`` file under `FOLDERS` of `root` (path and
    bytes), ``pyproject.toml``, Python's version, the `LIBRARIES`'
    versions and the ``INTERLACED_*`` environment variables."""
    root = Path(root)
    digest = hashlib.sha256()
    files = sorted(path for folder in FOLDERS
                   for path in (root / folder).rglob('*')
                   if path.suffix in SUFFIXES and path.is_file()
                   and '__pycache__' not in path.parts
                   and '.ipynb_checkpoints' not in path.parts)
    for path in [*files, root / 'pyproject.toml']:
        digest.update(str(path.relative_to(root)).encode() + b'\0')
        digest.update(path.read_bytes() + b'\0')
    context = {'python': sys.version,
               'libraries': {name: _version(name) for name in LIBRARIES},
               'environment': {key: value for key, value in
                               sorted(os.environ.items())
                               if key.startswith('INTERLACED_')}}
    digest.update(json.dumps(context, sort_keys=True).encode())
    return digest.hexdigest()


def remove_stamp(folder):
    """Remove the stamp of `folder`: a build has begun."""
    (Path(folder) / STAMP).unlink(missing_ok=True)


def write_stamp(folder, digest, executed):
    """Stamp `folder`: the notebooks `executed` (paths relative to the
    repository) were executed into it on sources of `digest`."""
    folder = Path(folder)
    if folder.is_dir():
        (folder / STAMP).write_text(json.dumps(
            {'digest': digest, 'executed': sorted(map(str, executed))},
            indent=1), encoding='utf-8')


def site_copy(path, digest, folder=EXECUTED):
    """The site's executed copy of the notebook at `path`, or None where
    there is none, its stamp is not `digest` (`sources_digest`) or the
    last build did not execute it."""
    try:
        stamp = json.loads((Path(folder) / STAMP).read_text(
            encoding='utf-8'))
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    relative = Path(path).resolve().relative_to(ROOT)
    copy = Path(folder) / relative
    if (stamp.get('digest') != digest
            or str(relative) not in stamp.get('executed', ())
            or not copy.is_file()):
        return None
    return nbformat.read(copy, as_version=4)
