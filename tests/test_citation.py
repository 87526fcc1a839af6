"""CITATION.cff: a Citation File Format 1.2.0 file that says what
pyproject.toml says, and cites the paper and the method's source.

The keys checked are those the format requires (``cff-version``,
``message``, ``title``, ``authors``; a reference's ``type``, ``title``
and ``authors``).  PyYAML reads it (the test extra's jupyterlab brings
it, through jupyter-events).
"""

import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).parents[1]


def project(key):
    """A string value of pyproject.toml's ``[project]`` table.

    A small reader (tomllib is Python 3.11's): the table's lines up to the
    next table, ``key = "value"``.
    """
    text = (ROOT / 'pyproject.toml').read_text(encoding='utf-8')
    table = text.split('[project]', 1)[1].split('\n[', 1)[0]
    match = re.search(rf'^{re.escape(key)}\s*=\s*"([^"]*)"', table, re.M)
    assert match, f'pyproject.toml has no [project] {key}'
    return match.group(1)


@pytest.fixture(scope='module')
def citation():
    return yaml.safe_load((ROOT / 'CITATION.cff').read_text(encoding='utf-8'))


def test_the_file_has_the_keys_the_format_requires(citation):
    assert citation['cff-version'] == '1.2.0'
    for key in ('message', 'title'):
        assert isinstance(citation[key], str) and citation[key].strip()
    assert citation['type'] == 'software'
    check_authors(citation['authors'])


def check_authors(authors):
    assert isinstance(authors, list) and authors
    for author in authors:
        # A person (family-names) or an entity (name).
        assert {'family-names', 'name'} & set(author), author


def test_the_software_is_the_project_of_pyproject(citation):
    assert citation['title'] == project('name') == 'interlaced'
    assert citation['version'] == project('version')
    assert citation['license'] == project('license') == 'BSD-3-Clause'


def test_it_cites_the_seed_paper_as_far_as_its_text_says(citation):
    paper = reference(citation, 'Observer based adaptive nonlinear')
    assert [(a['given-names'], a['family-names']) for a in paper['authors']] \
        == [('Valentin', 'Petrov'), ('Stanislav', 'Darmonski')]
    assert {a['affiliation'] for a in paper['authors']} == {
        'Doctoral Degree Programme, FEEC BUT'}
    assert 'Stanislav Klusacek' in paper['notes']
    # The text prints neither: none is made up.
    assert not {'year', 'date-published', 'journal', 'conference',
                'collection-title', 'doi'} & set(paper)


def test_it_cites_the_method_s_source(citation):
    method = reference(citation, 'Interlaced controller-observer design')
    assert [a['family-names'] for a in method['authors']] == [
        'Kanellakopoulos', 'Krstic', 'Kokotovic']
    assert method['type'] == 'conference-paper'
    assert method['conference']['name'] == 'American Control Conference'
    assert method['year'] == 1992


def reference(citation, title):
    """The one reference whose title starts with `title`."""
    for entry in citation['references']:
        assert isinstance(entry['type'], str)
        check_authors(entry['authors'])
    found = [entry for entry in citation['references']
             if ' '.join(entry['title'].split()).startswith(title)]
    assert len(found) == 1, [entry['title'] for entry in
                             citation['references']]
    return found[0]
