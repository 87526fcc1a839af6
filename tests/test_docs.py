"""The documentation site: every public name has its page, every notebook
page its outputs, and the README is a front page.

The site's tests read a built site (``docs/_build/html``; CI builds it
before the suite runs)::

    pip install -e '.[docs]'
    sphinx-build -j auto -W --keep-going -b html docs docs/_build/html

Where it is missing or older than the notebooks, they skip saying so,
and under CI (``CI=true``) they fail: there the site must have been
built.  The tables the site generates from the code are checked without
a site, on the code itself (``docs/_ext/interlaced_docs.py``, which needs
Sphinx: the same rule).
"""

import html.parser
import importlib.util
import os
import re
from pathlib import Path

import nbformat
import pytest

import blocks
import systems

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / 'docs'
SITE = DOCS / '_build' / 'html'
#: Where myst-nb keeps the notebooks it executed for the site.
EXECUTED = DOCS / '_build' / 'jupyter_execute'
BUILD = "sphinx-build -j auto -W --keep-going -b html docs docs/_build/html"

NOTEBOOKS = sorted((ROOT / 'notebooks').glob('*.ipynb')) + sorted(
    (ROOT / 'notebooks' / 'solutions').glob('*.ipynb'))
PUBLIC = [f'{package.__name__}.{name}' for package in (blocks, systems)
          for name in package.__all__]


def _missing(problem):
    """Skip for `problem`, or fail under CI, where nothing may be missing."""
    if os.environ.get('CI') == 'true':
        pytest.fail(problem)
    pytest.skip(problem)


def site():
    """The built site's folder; a skip (a failure under CI) where it is
    missing or older than a notebook it renders."""
    problem = None
    if not (SITE / 'index.html').is_file():
        problem = f"no site at {SITE.relative_to(ROOT)}"
    else:
        built = (SITE / 'index.html').stat().st_mtime
        stale = [p.name for p in NOTEBOOKS if p.stat().st_mtime > built]
        if stale:
            problem = f"the site is older than {', '.join(stale)}"
    if problem is not None:
        _missing(f"{problem}: build it with {BUILD}")
    return SITE


class _Page(html.parser.HTMLParser):
    """A page's element ids, notebook cells, cell outputs and images."""

    def __init__(self, text):
        super().__init__()
        self.ids, self.cells, self.outputs, self.images = set(), 0, 0, 0
        self._in_output = []
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if 'id' in attrs:
            self.ids.add(attrs['id'])
        classes = (attrs.get('class') or '').split()
        if tag == 'div' and 'cell' in classes:
            self.cells += 1
        if tag == 'div' and 'cell_output' in classes:
            self.outputs += 1
        if tag == 'img' and '_images/' in (attrs.get('src') or ''):
            self.images += 1


def page(path):
    return _Page(path.read_text(encoding='utf-8'))


def test_every_public_name_has_a_page_in_the_api_reference():
    api = site() / 'api'
    documented = set()
    for path in api.glob('*.html'):
        documented |= page(path).ids
    missing = [name for name in PUBLIC if name not in documented]
    assert not missing, (f"public names without a page in the API "
                         f"reference: {missing}")


def test_the_api_reference_lists_each_package():
    text = (site() / 'api.html').read_text(encoding='utf-8')
    for package in ('blocks', 'systems'):
        assert f'api/{package}.html' in text


@pytest.mark.parametrize('path', NOTEBOOKS,
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_every_notebook_page_shows_its_outputs(path):
    relative = path.relative_to(ROOT).with_suffix('')
    rendered = site() / relative.with_suffix('.html')
    assert rendered.is_file(), f"{relative}: no page in the site"
    executed = EXECUTED / relative.with_suffix('.ipynb')
    assert executed.is_file(), (f"{relative}: the site's build did not "
                                "execute it (nb_execution_mode)")
    notebook = nbformat.read(executed, as_version=4)
    code = [cell for cell in notebook.cells if cell.cell_type == 'code']
    assert [cell.execution_count for cell in code] == list(
        range(1, len(code) + 1)), f"{relative}: not every cell ran"
    errors = [output for cell in code for output in cell.outputs
              if output.output_type == 'error']
    assert not errors, f"{relative}: a cell raised"
    with_outputs = [cell for cell in code if cell.outputs]
    assert with_outputs, f"{relative}: executed without any output"
    shown = page(rendered)
    assert shown.outputs == len(with_outputs), (
        f"{relative}: {shown.outputs} outputs shown, {len(with_outputs)} "
        "cells have outputs")
    pictures = sum('image/png' in output.get('data', {})
                   for cell in code for output in cell.outputs)
    assert shown.images >= pictures, f"{relative}: pictures missing"


def test_the_site_s_notebooks_are_the_repository_s():
    pages = {p.relative_to(site()).with_suffix('') for p in
             (site() / 'notebooks').rglob('*.html')}
    assert pages == {p.relative_to(ROOT).with_suffix('')
                     for p in NOTEBOOKS}


# -- the generated tables, on the code -----------------------------------

def _generator():
    """The site's generator of tables (it needs Sphinx: the docs extra)."""
    if importlib.util.find_spec('sphinx') is None:
        _missing("Sphinx is not installed: pip install -e '.[docs]'")
    spec = importlib.util.spec_from_file_location(
        'interlaced_docs', DOCS / '_ext' / 'interlaced_docs.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_parameter_of_the_loops_has_a_unit_meaning_and_source():
    rows = _generator().parameter_rows()          # raises naming a gap
    names = {row[0].strip('`') for row in rows}
    for _, _, loop in _generator().loops():
        assert blocks.parameter_names(loop) <= names
    assert {'a1', 'c1', 'kp', 'pid_kp', 'noise_std'} <= names


def test_every_signal_of_the_loops_has_a_unit_and_meaning():
    rows = _generator().signal_rows()             # raises naming a gap
    names = {row[0].strip('`') for row in rows}
    assert {'v', 'theta', 'theta_meas', 'i_ref', 'u', 'V'} <= names


def test_a_value_from_no_known_source_fails_the_table():
    generator = _generator()
    arm = blocks.arm(1.0, 2.0, 3.0)
    with pytest.raises(Exception, match="'a1' of block 'arm' is 1.0"):
        generator.value_source(arm, 'a1', 1.0)


# -- the README as a front page ------------------------------------------

README = (ROOT / 'README.md').read_text()


def test_the_readme_is_a_front_page():
    assert len(README.splitlines()) <= 150
    quick = README.split('## Quick start', 1)[1].split('```bash\n', 1)[1]
    commands = quick.split('```', 1)[0].strip().splitlines()
    assert commands == [
        'pip install -e . && interlaced',
        "pip install -e '.[test]' && python -m pytest -n auto --dist "
        "loadgroup"]
    assert "pip install -e '.[docs]' && " + BUILD in README


def test_the_readme_s_links_reach_pages_that_exist():
    links = re.findall(r'\]\((docs/[^)#]+)', README)
    assert links
    missing = [link for link in links if not (ROOT / link).is_file()]
    assert not missing
