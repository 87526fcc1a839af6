"""The teaching notebooks: they run, and every toolbox name they cite exists.

Each notebook runs top to bottom, headless, without error; its text
(markdown and code, comments included) names only toolbox functions,
blocks and signals that exist, its code reaches no private name (an
attribute ``._x``, a module or name ``_x`` imported: what a student
copies must be the public API), and it says nothing of how long a run
takes (timings are printed where measured, not written into prose).
"""

import ast
import importlib
import importlib.metadata
import re
from pathlib import Path

import control as ct
import matplotlib.lines
import nbformat
import numpy as np
import pytest

import blocks
import systems

from .conftest import execute, executed_notebook, notebook_params

NOTEBOOKS = sorted((Path(__file__).parents[1] / 'notebooks').glob('*.ipynb'))

#: Module prefixes as the notebooks write them, and the module meant.
PREFIXES = {'systems': 'systems', 'blocks': 'blocks',
            'figures': 'systems.figures', 'widgets': 'systems.widgets',
            'paper': 'systems.studies.paper'}
DOTTED = re.compile(r'(?<![\w.])(' + '|'.join(PREFIXES)
                    + r')((?:\.[A-Za-z_]\w*)+)')
#: A backquoted identifier in markdown that reads like a function, block,
#: signal or parameter name (an underscore, or a call).
QUOTED = re.compile(r'`([A-Za-z_]\w*)(\(|`)')
#: Words that state how long something takes.
TIMING = re.compile(
    r'\b(takes?|took|taking|needs?)\s+(about|several|a\s+few|tens\s+of|'
    r'minutes|seconds|one|two|five|ten|\d)|\b(under|within)\s+(a|one|two)'
    r'\s+minutes?\b|\bseconds?\s+to\s+simulate\b|\bslow\s+run\b|'
    r'\bruns?\s+(are|is)\s+slow\b|\bquick\b', re.IGNORECASE)


def sources(path, kind=None):
    notebook = nbformat.read(path, as_version=4)
    return [cell.source for cell in notebook.cells
            if kind is None or cell.cell_type == kind]


def resolve(prefix, attributes):
    """The object `prefix.attributes` names, importing submodules."""
    name = PREFIXES[prefix]
    value = importlib.import_module(name)
    for attribute in attributes.split('.')[1:]:
        if not hasattr(value, attribute):
            name = f'{name}.{attribute}'
            value = importlib.import_module(name)   # ModuleNotFoundError
            continue
        value = getattr(value, attribute)
        name = f'{name}.{attribute}'
    return value


def toolbox_names():
    """Names a notebook may backquote: the toolbox's and its loops'."""
    names = set()
    for module in ('systems', 'blocks', 'systems.figures',
                   'systems.figures.block_diagram', 'systems.widgets',
                   'systems.studies.paper', 'systems.analysis.linear',
                   'systems.loops.comparisons', 'systems.simulation.changes'):
        names |= set(dir(importlib.import_module(module)))
    # The public attributes (methods, fields) of the public classes, such
    # as `VerifyReport.with_limit` or a requirement's `margin`.
    for module in (systems, blocks, systems.requirements):
        for name in module.__all__:
            value = getattr(module, name)
            if isinstance(value, type):
                names |= {attribute for attribute in dir(value)
                          if not attribute.startswith('_')}
    sensor = blocks.angle_sensor(noise_std=1e-3, bandwidth=20.0,
                                 duration=1.0, seed=0)
    for loop in (systems.adaptive_loop(sensor=sensor), systems.pid_loop(),
                 systems.adaptive_loop(ideal_current=True),
                 systems.feedforward_pid_loop(),
                 systems.adaptive_loop(digital=blocks.Digital(1e-3,
                                                              delay=True))):
        names |= set(loop.input_labels) | set(loop.output_labels)
        names |= set(loop.state_labels) | blocks.parameter_names(loop)
        for block in loop.syslist:
            names |= {block.name, *block.input_labels, *block.output_labels,
                      *block.state_labels}
    # python-control, numpy and matplotlib methods the text speaks of.
    names |= set(dir(ct)) | set(dir(ct.NonlinearIOSystem)) | set(dir(np))
    return names | set(dir(matplotlib.lines.Line2D))


def code_of(source):
    """A code cell's Python: its IPython magics and shell lines left out."""
    return '\n'.join(line for line in source.splitlines()
                     if not line.lstrip().startswith(('%', '!')))


def private(name):
    """Whether a name is private: ``_x``, not a dunder ``__x__``."""
    return name.startswith('_') and not (name.startswith('__')
                                         and name.endswith('__'))


def private_access(source):
    """The private names a code cell reaches: attributes (``x._y``,
    ``getattr(x, '_y')``) and imports (``from m import _y``, ``import
    m._y``, ``from m._y import z``)."""
    found = []
    for node in ast.walk(ast.parse(code_of(source))):
        if isinstance(node, ast.Attribute) and private(node.attr):
            found.append(f'.{node.attr}')
        elif isinstance(node, ast.Call) and getattr(node.func, 'id', None) \
                in ('getattr', 'setattr', 'hasattr') and len(node.args) > 1 \
                and isinstance(node.args[1], ast.Constant) \
                and isinstance(node.args[1].value, str) \
                and private(node.args[1].value):
            found.append(f"{node.func.id}(..., {node.args[1].value!r})")
        elif isinstance(node, ast.ImportFrom | ast.Import):
            modules = [node.module or ''] if isinstance(node, ast.ImportFrom) \
                else [alias.name for alias in node.names]
            names = [alias.name for alias in node.names] \
                if isinstance(node, ast.ImportFrom) else []
            found += [module for module in modules
                      if any(map(private, module.split('.')))]
            found += [name for name in names if private(name)]
    return found


def defined_in(path):
    """Names the notebook's own code defines (variables, functions)."""
    names = set()
    for source in sources(path, 'code'):
        for node in ast.walk(ast.parse(code_of(source))):
            if isinstance(node, ast.Name):
                names.add(node.id)
            elif isinstance(node, ast.FunctionDef | ast.arg):
                names.add(getattr(node, 'name', None)
                          or getattr(node, 'arg', None))
    return names


@pytest.mark.parametrize('path', NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_stored_without_outputs(path):
    notebook = nbformat.read(path, as_version=4)
    for cell in notebook.cells:
        if cell.cell_type == 'code':
            assert not cell.outputs and cell.execution_count is None, (
                f"{path.name}: outputs are stored; clear them before "
                "committing")


@pytest.mark.parametrize('path', NOTEBOOKS, ids=lambda p: p.name)
def test_every_dotted_toolbox_name_exists(path):
    missing = []
    for source in sources(path):
        for match in DOTTED.finditer(source):
            try:
                resolve(match.group(1), match.group(0))
            except (AttributeError, ModuleNotFoundError):
                missing.append(match.group(0))
    assert not missing, f"{path.name} names what does not exist: {missing}"


@pytest.mark.parametrize('path', NOTEBOOKS, ids=lambda p: p.name)
def test_every_quoted_name_exists(path):
    known = toolbox_names() | defined_in(path)
    missing = sorted({match.group(1) for source in sources(path, 'markdown')
                      for match in QUOTED.finditer(source)
                      if ('_' in match.group(1) or match.group(2) == '(')
                      and match.group(1) not in known})
    assert not missing, (f"{path.name} quotes names that are neither the "
                         f"toolbox's nor its own: {missing}")


@pytest.mark.parametrize('path', NOTEBOOKS, ids=lambda p: p.name)
def test_no_private_name_in_code(path):
    found = sorted({name for source in sources(path, 'code')
                    for name in private_access(source)})
    assert not found, (f"{path.name} reaches private names: {found}; use "
                       "the public API")


@pytest.mark.parametrize('path', NOTEBOOKS, ids=lambda p: p.name)
def test_no_timing_words_in_prose(path):
    found = [match.group(0) for source in sources(path, 'markdown')
             for match in TIMING.finditer(source)]
    assert not found, f"{path.name} says how long things take: {found}"


def test_the_name_check_catches_a_missing_name(tmp_path):
    notebook = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_markdown_cell(
            'Draw `systems.pid_loop()` with `draw_loop` or '
            '`systems.figures.block_diagram.draw_loop`; it takes about '
            '10 s.')])
    path = tmp_path / 'bad.ipynb'
    nbformat.write(notebook, path)
    with pytest.raises(AssertionError, match='draw_loop'):
        test_every_dotted_toolbox_name_exists(path)
    with pytest.raises(AssertionError, match=r"\['draw_loop'\]"):
        test_every_quoted_name_exists(path)
    with pytest.raises(AssertionError, match='takes about'):
        test_no_timing_words_in_prose(path)


def test_the_private_check_catches_private_access(tmp_path):
    notebook = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell(
            '%matplotlib inline\n'
            'import dataclasses\n'
            'from blocks._interlaced import gain_product\n'
            'from systems.requirements.report import _moved\n'
            'import systems._private\n'
            'peaks = 10.0 - report._margins[:, :, :1]\n'
            "state = getattr(report, '_cache')\n"
            'name = report.__class__.__name__'),
        nbformat.v4.new_markdown_cell('`report._margins` in prose is '
                                      'not code')])
    path = tmp_path / 'private.ipynb'
    nbformat.write(notebook, path)
    with pytest.raises(AssertionError) as caught:
        test_no_private_name_in_code(path)
    assert str(caught.value).startswith(
        "private.ipynb reaches private names: ['._margins', '_moved', "
        "'blocks._interlaced', \"getattr(..., '_cache')\", "
        "'systems._private']")
    assert '__class__' not in str(caught.value)


@pytest.mark.slow
@pytest.mark.parametrize('path', notebook_params(NOTEBOOKS))
def test_notebook_executes(path):
    executed_notebook(path)


def test_a_cell_that_does_not_finish_fails_naming_the_cause(tmp_path):
    notebook = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell('import time\ntime.sleep(60)')])
    path = tmp_path / 'sleeps.ipynb'
    nbformat.write(notebook, path)
    with pytest.raises(pytest.fail.Exception,
                       match=r'sleeps.ipynb: a cell ran longer than 1 s: '
                             r'(most likely the ipykernel 7 hang|a cell that '
                             r'became that slow)'):
        execute(path, timeout=1)


def test_the_notebooks_are_all_there():
    assert [p.name for p in NOTEBOOKS] == [
        '01_paper_reproduction.ipynb', '02_adaptive_vs_pid.ipynb',
        '03_inside_the_design.ipynb', '04_robustness.ipynb',
        '05_requirements_and_the_worst_plant.ipynb',
        '06_going_digital.ipynb']
