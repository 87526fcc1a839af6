"""Sphinx configuration of the toolbox's documentation site.

Build it offline, warnings as errors (CI does)::

    pip install -e '.[docs]'
    sphinx-build -j auto -W --keep-going -b html docs docs/_build/html

The pages are Markdown (MyST); the notebooks (``docs/notebooks`` is a
link to ``notebooks/``) are executed as the site is built, by myst-nb,
and a notebook that fails fails the build.  The API reference follows the
public names of `blocks` and `systems` (their ``__all__``), the tables
of parameters and signals follow the code: ``docs/_ext/interlaced_docs.py``
makes them.
"""

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE / '_ext'), str(HERE.parent)]

project = 'interlaced'
author = 'the interlaced authors'
copyright = 'the interlaced authors, BSD-3-Clause'

extensions = [
    'myst_nb',                      # Markdown pages and the notebooks
    'sphinx.ext.autodoc',
    'sphinx.ext.autosummary',
    'numpydoc',
    'sphinx.ext.mathjax',
    'interlaced_docs',              # the generated tables, the API's data
]

root_doc = 'index'
exclude_patterns = [
    '_build', '.jupyter_cache', 'jupyter_execute', '**.ipynb_checkpoints',
    # Included in the studies page, not a page of its own (the variation
    # study writes it: python -m systems.studies.variation).
    'parameter_variation.md',
]
templates_path = ['_templates']

# -- The pages: MyST ---------------------------------------------------------
myst_enable_extensions = ['dollarmath', 'colon_fence', 'deflist']
myst_heading_anchors = 3

# -- The notebooks: myst-nb executes each one as the site is built ----------
# 'force': every notebook is run whenever it is read (a full build, as
# CI's, runs each once); they are stored without outputs, so 'auto' would
# do the same.  Not 'cache': jupyter-cache keys a notebook by its code
# cells, and would keep outputs that a change of the toolbox made stale.
nb_execution_mode = 'force'
# A notebook that raises fails the build (and its traceback is shown).
nb_execution_raise_on_error = True
nb_execution_show_tb = True
# Seconds a cell may take: the slowest takes a fraction of it, as in the
# tests (tests/conftest.py, CELL_TIMEOUT), with room for a loaded machine.
nb_execution_timeout = 300
# The kernels inherit this environment: a matplotlib backend chosen for
# scripts (MPLBACKEND=Agg, as CI sets for the tests) would keep the
# notebooks' figures from showing; the kernel's own inline one is used.
os.environ.pop('MPLBACKEND', None)
# Each notebook runs in its own folder, as the tests run it.
nb_execution_in_temp = False
nb_merge_streams = True

# -- API reference: autosummary over the packages' __all__ ------------------
autosummary_generate = True
autosummary_ignore_module_all = False       # a package's __all__ is its API
autosummary_imported_members = True         # defined in the rooms
autodoc_default_options = {'members': False}
autodoc_typehints = 'none'
autodoc_member_order = 'bysource'
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
default_role = 'py:obj'

# -- HTML ---------------------------------------------------------------------
html_theme = 'pydata_sphinx_theme'
html_title = 'interlaced'
html_static_path = ['_static']
html_css_files = ['tables.css']
html_theme_options = {
    'navigation_with_keys': False,
    'show_toc_level': 2,
    'secondary_sidebar_items': ['page-toc'],
    'footer_start': ['copyright'],
    'footer_end': [],
}
# The section's navigation where a section has pages (the API, the
# notebooks); none elsewhere, so that the tables have the width.
html_sidebars = {'*': [], 'api': ['sidebar-nav-bs'],
                 'notebooks': ['sidebar-nav-bs']}
