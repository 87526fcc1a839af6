"""The tests take the site's executed notebooks only where they were
executed on the sources as they are (`tests.site_notebooks`)."""

import shutil

import nbformat

from .site_notebooks import (
    ROOT,
    remove_stamp,
    site_copy,
    sources_digest,
    write_stamp,
)

LESSON = ROOT / 'notebooks' / '01_paper_reproduction.ipynb'


def small_tree(root):
    for folder, name, text in (('blocks', 'a.py', 'x = 1\n'),
                               ('systems', 'b.py', 'y = 2\n'),
                               ('notebooks', 'c.ipynb', '{}\n')):
        (root / folder).mkdir(parents=True)
        (root / folder / name).write_text(text)
    (root / 'pyproject.toml').write_text('[project]\n')


def test_the_digest_follows_code_notebooks_and_switches(tmp_path,
                                                        monkeypatch):
    small_tree(tmp_path)
    monkeypatch.delenv('INTERLACED_COMPILED', raising=False)
    first = sources_digest(tmp_path)
    assert sources_digest(tmp_path) == first
    (tmp_path / 'systems' / '__pycache__').mkdir()
    (tmp_path / 'systems' / '__pycache__' / 'b.pyc').write_bytes(b'\0')
    (tmp_path / 'notebooks' / 'figure.png').write_bytes(b'\0')
    assert sources_digest(tmp_path) == first       # neither is a source
    (tmp_path / 'systems' / 'b.py').write_text('y = 3\n')
    second = sources_digest(tmp_path)
    assert second != first
    (tmp_path / 'notebooks' / 'c.ipynb').write_text('{"cells": []}\n')
    assert sources_digest(tmp_path) != second
    third = sources_digest(tmp_path)
    monkeypatch.setenv('INTERLACED_COMPILED', '0')
    assert sources_digest(tmp_path) != third


def test_a_copy_is_taken_only_under_today_s_stamp(tmp_path):
    copy = tmp_path / 'notebooks' / LESSON.name
    copy.parent.mkdir()
    shutil.copy(LESSON, copy)
    relative = LESSON.relative_to(ROOT)
    assert site_copy(LESSON, 'abc', tmp_path) is None     # no stamp
    write_stamp(tmp_path, 'abc', [relative])
    taken = site_copy(LESSON, 'abc', tmp_path)
    assert taken == nbformat.read(LESSON, as_version=4)
    assert site_copy(LESSON, 'other', tmp_path) is None   # sources changed
    write_stamp(tmp_path, 'abc', [])                      # not re-executed
    assert site_copy(LESSON, 'abc', tmp_path) is None
    write_stamp(tmp_path, 'abc', [relative])
    remove_stamp(tmp_path)                                # a build begun
    assert site_copy(LESSON, 'abc', tmp_path) is None
    (tmp_path / 'stamp.json').write_text('{"digest": "ab')  # cut off
    assert site_copy(LESSON, 'abc', tmp_path) is None
