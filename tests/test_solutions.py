"""The solutions to the lessons' exercises (`notebooks/solutions/`).

One solutions notebook a lesson, named after it; one answer a exercise,
in order, under the exercise's own title (``## 3. An unknown payload``
for ``3. **An unknown payload.**``); each runs top to bottom, headless,
and every number its prose states is what a cell above it prints (the
claims of `tests/test_notebook_claims.py`).  The lessons' name checks
apply to them as they are (`tests/test_notebooks.py`): stored without
outputs, toolbox names that exist, no private names, no timing words.
"""

import re
from pathlib import Path

import nbformat
import pytest

from . import test_notebooks as lessons
from .conftest import executed_notebook, notebook_params
from .test_notebook_claims import claims, disagreements

FOLDER = Path(__file__).parents[1] / 'notebooks' / 'solutions'
SOLUTIONS = sorted(FOLDER.glob('*.ipynb'))

#: A numbered exercise of a lesson: ``3. **An unknown payload.** ...``.
EXERCISE = re.compile(r'^(\d+)\.\s+\*\*(.+?)\*\*', re.M)
#: An answer's heading in a solutions notebook: ``## 3. An unknown payload``.
ANSWER = re.compile(r'^##\s+(\d+)\.\s+(.+?)\s*$', re.M)


def title(text):
    """A title without its closing punctuation, on one line."""
    return ' '.join(text.split()).rstrip('.?!:')


def exercises(lesson):
    """``[(number, title)]`` of the lesson's ``## Exercises`` cell."""
    cells = [source for source in lessons.sources(lesson, 'markdown')
             if '## Exercises' in source]
    assert len(cells) == 1, f'{lesson.name}: one Exercises cell'
    section = cells[0].split('## Exercises', 1)[1]
    return [(int(n), title(name)) for n, name in EXERCISE.findall(section)]


def answers(solutions):
    """``[(number, title)]`` of the solutions' answer headings."""
    return [(int(n), title(name))
            for source in lessons.sources(solutions, 'markdown')
            for n, name in ANSWER.findall(source)]


def test_every_lesson_has_its_solutions():
    assert [path.name for path in SOLUTIONS] == [
        f'{lesson.stem}_solutions.ipynb' for lesson in lessons.NOTEBOOKS]


@pytest.mark.parametrize('lesson', lessons.NOTEBOOKS, ids=lambda p: p.name)
def test_every_exercise_is_answered_in_order(lesson):
    asked = exercises(lesson)
    assert [n for n, _ in asked] == list(range(1, len(asked) + 1))
    assert len(asked) >= 5, f'{lesson.name} has {len(asked)} exercises'
    assert answers(FOLDER / f'{lesson.stem}_solutions.ipynb') == asked


@pytest.mark.parametrize('path', SOLUTIONS, ids=lambda p: p.name)
def test_the_lessons_name_checks_hold(path):
    lessons.test_notebook_is_stored_without_outputs(path)
    lessons.test_every_dotted_toolbox_name_exists(path)
    lessons.test_every_quoted_name_exists(path)
    lessons.test_no_private_name_in_code(path)
    lessons.test_no_timing_words_in_prose(path)


@pytest.mark.parametrize('path', SOLUTIONS, ids=lambda p: p.name)
def test_the_answers_state_numbers_by_claims(path):
    assert claims(nbformat.read(path, as_version=4)), path.name


def test_a_missing_answer_is_caught(tmp_path):
    path = tmp_path / 'partial_solutions.ipynb'
    nbformat.write(nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_markdown_cell('## 1. True initial estimates\n\n'
                                      'Smaller, not zero.'),
        nbformat.v4.new_markdown_cell('## 3. An unknown payload')]), path)
    assert answers(path) == [(1, 'True initial estimates'),
                             (3, 'An unknown payload')]
    lesson = lessons.NOTEBOOKS[0]
    assert answers(path) != exercises(lesson)[:2]


@pytest.mark.slow
@pytest.mark.parametrize('path', notebook_params(SOLUTIONS))
def test_solutions_run_and_state_what_they_print(path):
    wrong = disagreements(executed_notebook(path))
    assert not wrong, f'{path.name}:\n' + '\n'.join(wrong)
