"""Every number the notebooks' text quotes from a result is that result.

The convention (a student sees only the number): in markdown, a number
that a cell computes is followed by an HTML comment naming it,

    the phase margin is 38.5<!-- claim phase_margin --> degrees

and a code cell above prints it as ``phase_margin = 38.46``.  The test
runs the notebook and compares each claimed number with the last value
printed under its name above it, at the precision written: ``38.5``
claims 38.45 to 38.55, ``1.2e-8`` (or ``$1.2 \\times 10^{-8}$``) claims
1.15e-8 to 1.25e-8, and a bare power of ten ``$10^{-9}$`` claims the
order of magnitude.  A changed result fails here instead of leaving the
text wrong.  The executed notebooks are also checked to carry nothing
that a classroom without internet cannot show (no http(s) reference in
any output: the animation of notebook 01 is an embedded GIF).
"""

import math
import re
from pathlib import Path
from typing import NamedTuple

import nbformat
import pytest

from .conftest import executed_notebook, notebook_params

NOTEBOOKS = sorted((Path(__file__).parents[1] / 'notebooks').glob('*.ipynb'))

MINUS = '[-\N{MINUS SIGN}]'
MANTISSA = rf'{MINUS}?\d+(?:\.\d+)?'
#: A claimed number, just before its marker: 0.0309, 1.2e-8,
#: $1.2 \times 10^{-8}$ or $10^{-9}$.
WRITTEN = re.compile(
    rf'(?:(?P<plain>{MANTISSA}(?:e[-+]?\d+)?)'
    rf'|\$(?P<mantissa>{MANTISSA})\s*\\times\s*10\^\{{?(?P<exp>{MINUS}?\d+)'
    rf'\}}?\$'
    rf'|\$10\^\{{?(?P<power>{MINUS}?\d+)\}}?\$)'
    r'\s*<!--\s*claim\s+(?P<key>\S+)\s*-->')
MARKER = re.compile(r'<!--\s*claim\s+(\S+)\s*-->')
NUMBER = r'([-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?)'


class Claim(NamedTuple):
    """A number in a markdown cell that a result above it must match."""

    cell: int
    key: str
    text: str          # as written, e.g. '1.2e-8' or '$10^{-9}$'
    value: float
    decimals: int | None   # of the mantissa; None: an order of magnitude
    exponent: int


def _float(text):
    return float(text.replace('\N{MINUS SIGN}', '-'))


def _claim(cell, match):
    key = match['key']
    if match['plain'] is not None:
        mantissa, _, exponent = match['plain'].partition('e')
        exponent = int(exponent or 0)
    elif match['mantissa'] is not None:
        mantissa, exponent = match['mantissa'], int(_float(match['exp']))
    else:
        return Claim(cell, key, match[0], 10.0 ** _float(match['power']),
                     None, int(_float(match['power'])))
    decimals = len(mantissa.partition('.')[2])
    return Claim(cell, key, match[0], _float(mantissa) * 10.0 ** exponent,
                 decimals, exponent)


def claims(notebook):
    """Every claim of the markdown cells; a marker without a number raises."""
    found = []
    for index, cell in enumerate(notebook.cells):
        if cell.cell_type != 'markdown':
            continue
        matched = list(WRITTEN.finditer(cell.source))
        keys = [m['key'] for m in matched]
        bare = [key for key in MARKER.findall(cell.source) if key not in keys]
        if bare:
            raise AssertionError(f'cell {index}: claim markers {bare} follow '
                                 'no number')
        found += [_claim(index, match) for match in matched]
    return found


def output_text(cell):
    """What a code cell printed or returned, as text."""
    texts = []
    for output in cell.get('outputs', []):
        if output.output_type == 'stream':
            texts.append(output.text)
        elif 'text/plain' in output.get('data', {}):
            texts.append(output.data['text/plain'])
    return '\n'.join(texts)


def printed(notebook, key, before):
    """The value printed last as ``key = value`` above cell `before`."""
    pattern = re.compile(rf'(?<![\w.]){re.escape(key)} = {NUMBER}')
    for cell in reversed(notebook.cells[:before]):
        if cell.cell_type == 'code':
            values = pattern.findall(output_text(cell))
            if values:
                return float(values[-1])
    return None


def agrees(claim, value):
    """Whether `value` rounds to the claim at the precision written."""
    if claim.decimals is None:
        return value != 0 and abs(math.log10(abs(value))
                                  - claim.exponent) <= 0.5
    half_unit = 0.5 * 10.0 ** (claim.exponent - claim.decimals)
    return abs(value - claim.value) <= half_unit * (1 + 1e-9)


def disagreements(notebook):
    """Every claim whose value differs, or that no cell above prints."""
    wrong = []
    for claim in claims(notebook):
        value = printed(notebook, claim.key, claim.cell)
        if value is None:
            wrong.append(f'cell {claim.cell}: {claim.key} (written '
                         f'{claim.text!r}) is printed by no cell above it')
        elif not agrees(claim, value):
            wrong.append(f'cell {claim.cell}: {claim.key} is written '
                         f'{claim.text!r}, the cell above prints {value:g}')
    return wrong


#: The notebooks whose prose follows the convention (a notebook added
#: later joins this list once its computed numbers carry markers).
CLAIMED = ('01_paper_reproduction.ipynb', '02_adaptive_vs_pid.ipynb',
           '03_inside_the_design.ipynb', '04_robustness.ipynb',
           '06_going_digital.ipynb')


@pytest.mark.parametrize('name', CLAIMED)
def test_notebook_quotes_its_results_by_claims(name):
    path = NOTEBOOKS[0].parent / name
    assert claims(nbformat.read(path, as_version=4)), name


@pytest.mark.slow
@pytest.mark.parametrize('path', notebook_params(NOTEBOOKS))
def test_every_claimed_number_is_what_its_cell_prints(path):
    wrong = disagreements(executed_notebook(path))
    assert not wrong, f'{path.name}:\n' + '\n'.join(wrong)


@pytest.mark.slow
@pytest.mark.parametrize('path', notebook_params(NOTEBOOKS))
def test_outputs_need_no_internet(path):
    notebook = executed_notebook(path)
    online = [index for index, cell in enumerate(notebook.cells)
              if cell.cell_type == 'code'
              and re.search(r'https?://', str(cell.get('outputs', [])))]
    assert not online, (f'{path.name}: the outputs of cells {online} load '
                        'something from the internet')


@pytest.mark.slow
@pytest.mark.xdist_group('01_paper_reproduction.ipynb')
def test_notebook_01_animation_is_an_embedded_gif():
    path = next(p for p in NOTEBOOKS if p.name.startswith('01_'))
    cells = [cell for cell in executed_notebook(path).cells
             if 'FuncAnimation' in cell.source]
    assert len(cells) == 1
    kinds = [kind for output in cells[0].outputs
             for kind in output.get('data', {})]
    # Frames the notebook carries: shown offline, in JupyterLab and in a
    # static render alike.
    assert 'image/gif' in kinds and 'text/html' not in kinds


def _notebook(markdown, printout):
    code = nbformat.v4.new_code_cell(f'print({printout!r})')
    code.outputs = [nbformat.v4.new_output('stream', name='stdout',
                                           text=printout + '\n')]
    return nbformat.v4.new_notebook(cells=[
        code, nbformat.v4.new_markdown_cell(markdown)])


@pytest.mark.parametrize('markdown, printout', [
    ('IAE 0.0309<!-- claim iae --> rad s', 'iae = 0.030912'),
    ('about 0.2<!-- claim noise --> A', 'noise = 0.174'),
    ('residual $1.2 \\times 10^{-8}$<!-- claim r -->', 'r = 1.23e-08'),
    ('residual 1.2e-8<!-- claim r -->', 'r = 1.2e-08'),
    ('of order $10^{-9}$<!-- claim r -->', 'r = 2.1e-09'),
    ('margin \N{MINUS SIGN}2.7<!-- claim gm_db --> dB', 'gm_db = -2.74'),
])
def test_a_claim_at_its_precision_agrees(markdown, printout):
    assert disagreements(_notebook(markdown, printout)) == []


@pytest.mark.parametrize('markdown, printout, message', [
    ('IAE 0.0309<!-- claim iae --> rad s', 'iae = 0.0312', 'prints 0.0312'),
    ('about 1e-9<!-- claim r -->', 'r = 1.2e-08', 'prints 1.2e-08'),
    ('of order $10^{-9}$<!-- claim r -->', 'r = 1.2e-08', "'$10^{-9}$"),
    ('IAE 0.0309<!-- claim iae --> rad s', 'iae: 0.0309', 'no cell above'),
    ('IAE 0.0309<!-- claim iae --> rad s', 'xiae = 0.0309', 'no cell above'),
])
def test_a_changed_result_fails(markdown, printout, message):
    wrong = disagreements(_notebook(markdown, printout))
    assert len(wrong) == 1 and message in wrong[0]


def test_a_marker_without_a_number_is_refused():
    notebook = _notebook('the margin<!-- claim pm --> is fine', 'pm = 38.5')
    with pytest.raises(AssertionError, match=r"\['pm'\] follow no number"):
        claims(notebook)


def test_a_claim_below_its_cell_only():
    notebook = _notebook('IAE 0.0309<!-- claim iae -->', 'iae = 0.0309')
    notebook.cells.reverse()            # the number is printed below
    assert 'no cell above' in disagreements(notebook)[0]
