"""What the documentation site generates from the code.

* ``{parameter-table}``: every parameter of the blocks of the toolbox's
  loops, from the blocks themselves (`blocks.naming.own_params`, their
  `blocks.Declaration`): its block, meaning and unit (the vocabulary
  `systems.loops.parameters.PARAMETERS`), its value in the loop and where
  that value comes from, checked against the source it names;
* ``{physical-table}``: the physical arm (`systems.NOMINAL_PHYSICAL`);
* ``{signal-table}`` and ``{state-table}``: each loop's inputs and
  outputs (units and meanings from `systems.loops.signals.SIGNALS`) and
  its states, block by block, from the loop objects;
* the API reference's data: a public constant's ``#:`` comment lives in
  the module that defines it, not in the package face autosummary reads
  it from (`systems`, `blocks`), and is taken from there;
* the notebooks it executed are stamped with a digest of their sources,
  for the tests to reuse (``tests/site_notebooks.py``);
* the notebooks' execution reads the kernel's replies with the polled
  client of the tests (``tests/kernel_client.py``): nbclient's own read
  can miss a reply and wait out the cell's timeout.

A name the vocabulary lacks, a value that is not the one its source
gives, a loop signal without a unit: each fails the build, naming it.
"""

import functools
import importlib
import inspect
import math
import sys

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx.directives.other import TocTree
from sphinx.errors import ExtensionError
from sphinx.util.docutils import SphinxDirective
from sphinx.util.matching import patfilter

#: The loops the tables describe, by how they are built.
LOOPS = (
    ('adaptive', 'systems.adaptive_loop()'),
    ('ideal current', 'systems.adaptive_loop(ideal_current=True)'),
    ('frozen estimates', 'systems.adaptive_loop(adapt=False)'),
    ('PID', 'systems.pid_loop()'),
    ('PID + feed-forward', 'systems.feedforward_pid_loop()'),
    ('digital adaptive', 'systems.adaptive_loop(digital=blocks.Digital('
     '0.001, delay=True))'),
    ('PID, sensor', 'systems.pid_loop(sensor=blocks.angle_sensor())'),
)


@functools.cache
def loops():
    """The loops of `LOOPS`, built: (label, code, loop)."""
    import blocks
    import systems
    namespace = {'blocks': blocks, 'systems': systems}
    return tuple((label, code, eval(code, namespace))    # noqa: S307
                 for label, code in LOOPS)


# -- tables as docutils nodes ------------------------------------------------

def _inline(text):
    """Paragraph of `text`, its backquoted parts as literals."""
    paragraph = nodes.paragraph()
    for k, part in enumerate(str(text).split('`')):
        if part:
            paragraph += nodes.literal(part, part) if k % 2 else \
                nodes.Text(part)
    return paragraph


def table(headers, rows, widths=None):
    """A docutils table of strings (backquotes mark literals)."""
    group = nodes.tgroup(cols=len(headers))
    for width in widths or [1] * len(headers):
        group += nodes.colspec(colwidth=width)
    head, body = nodes.thead(), nodes.tbody()
    for target, lines in ((head, [headers]), (body, rows)):
        for line in lines:
            row = nodes.row()
            for cell in line:
                entry = nodes.entry()
                entry += _inline(cell)
                row += entry
            target += row
    group += head
    group += body
    return nodes.table('', group, classes=['generated-table',
                                           'colwidths-given'])


def number(value):
    """A parameter's value as the table prints it."""
    if isinstance(value, bool):
        return str(int(value))
    try:
        value = float(value)
    except (TypeError, ValueError):
        return f'`{value!r}`'
    if math.isinf(value):
        return 'inf' if value > 0 else '-inf'
    return f'{value:.6g}'


# -- where a value comes from ------------------------------------------------

def factories():
    """Each block factory of `blocks` by the name its blocks get."""
    import blocks
    found = {}
    for name in blocks.__all__:
        factory = getattr(blocks, name)
        if not inspect.isfunction(factory):
            continue
        named = inspect.signature(factory).parameters.get('name')
        if named is not None and isinstance(named.default, str):
            found[named.default] = name
    return found


def _default(function, argument):
    return inspect.signature(function).parameters[argument].default


def value_source(block, name, value):
    """Where the value of parameter `name` of `block` in the toolbox's
    loops comes from: a sentence, after checking the value is that
    source's."""
    import systems
    from systems.loops.comparisons import nominal_model
    from systems.loops.parameters import pid_gains

    factory = factories().get(block.name)
    sources = []
    if name in systems.NOMINAL_PLANT and block.name in ('arm', 'motor',
                                                        'monitor'):
        sources.append((systems.NOMINAL_PLANT[name],
                        '`systems.NOMINAL_PLANT`: `plant_parameters()` of '
                        '`NOMINAL_PHYSICAL`'))
    if name in systems.NOMINAL_GAINS:
        where = '`systems.NOMINAL_GAINS`'
        if name == 'Ti':
            where += ' (L/R of `NOMINAL_PHYSICAL`)'
        sources.append((systems.NOMINAL_GAINS[name], where))
    gains = pid_gains()
    if name in gains:
        pole = _default(pid_gains, 'pole')
        sources.append((gains[name], '`systems.pid_gains()`: a triple pole '
                        f'at s = -{pole:g} on the nominal plant' if
                        name != 'pid_tf' else '`systems.pid_gains()`: '
                        'its `filter_time`'))
    model = nominal_model()
    if name in model:
        sources.append((model[name], "`nominal_model()`: the nominal "
                        "plant's " + name[:-1]))
    if name == 'adapt':
        default = _default(systems.adaptive_loop, 'adapt')
        sources.append((float(default), '`systems.adaptive_loop(adapt='
                        f'{default})`'))
    if not sources and factory is not None:
        import blocks
        default = _default(getattr(blocks, factory), name)
        if default is not inspect.Parameter.empty:
            sources.append((default, f'the default of `blocks.{factory}`'))
    if not sources:
        raise ExtensionError(f"parameter table: no source known for "
                             f"{name!r} of block {block.name!r}")
    for expected, sentence in sources:
        if number(expected) == number(value):
            return sentence
    raise ExtensionError(
        f"parameter table: {name!r} of block {block.name!r} is "
        f"{value!r}, which is none of its sources' {sources!r}")


def blocks_of_loops():
    """The blocks of the loops of `LOOPS` by name, the first of each name
    (the loops build a block of one name from the same defaults; the
    digital loop's sampled copies, later in `LOOPS`, hold the same
    parameters)."""
    from blocks.naming import leaf_blocks
    found = {}
    for _, _, loop in loops():
        for block in leaf_blocks(loop.syslist):
            found.setdefault(block.name, block)
    return found


def meaning(name):
    """The unit and meaning of parameter `name` (a `Parameter`)."""
    from systems.loops.parameters import PARAMETERS
    known = PARAMETERS.get(name)
    if known is None:
        raise ExtensionError(
            f"parameter {name!r} has no unit and meaning: add it to "
            "systems.loops.parameters.PARAMETERS")
    return known


def parameter_rows():
    """Rows of the parameter table: one per parameter name, with every
    block that holds it (blocks share a name on purpose, with equal
    values), then each block's construction arguments."""
    import blocks
    from blocks.naming import own_params
    found = blocks_of_loops()
    names = factories()
    held, construction = {}, []
    for block in found.values():
        declared = blocks.declaration(block)
        factory = names.get(block.name)
        label = f'`{block.name}`' + (
            f' (`blocks.{factory}`)' if factory not in (None, block.name)
            else '')
        for name, value in own_params(block).items():
            held.setdefault(name, []).append((block, label, value))
        for name, value in declared.construction.items():
            known = meaning(name)
            construction.append([
                f'`{name}`', label, known.meaning + ' (fixed at '
                'construction)', known.unit, number(value),
                f'the default of `blocks.{factory}`'])
    rows = []
    for name, holders in held.items():
        values = {number(value) for _, _, value in holders}
        if len(values) > 1:
            raise ExtensionError(f"parameter table: {name!r} differs "
                                 f"between blocks: {holders!r}")
        sources = {value_source(block, name, value)
                   for block, _, value in holders}
        shared = all(name in blocks.declaration(block).shared
                     for block, _, _ in holders) and len(holders) > 1
        known = meaning(name)
        where = ', '.join(label for _, label, _ in holders)
        rows.append([f'`{name}`', where + (' (shared)' if shared else ''),
                     known.meaning, known.unit, values.pop(),
                     '; '.join(sorted(sources))])
    return rows + construction


class Generated(SphinxDirective):
    """A directive whose content is generated from the code: its page is
    read again at every build (the code may have changed)."""

    def run(self):
        self.env.note_reread()
        return self.generate()


class ParameterTable(Generated):
    """The parameters of the toolbox's blocks, as its loops hold them."""

    def generate(self):
        return [table(['name', 'block', 'meaning', 'unit', 'value',
                       'where the value comes from'], parameter_rows(),
                      [12, 21, 27, 9, 8, 23])]


class PhysicalTable(Generated):
    """The physical arm: `NOMINAL_PHYSICAL` with units and meanings."""

    def generate(self):
        import systems
        rows = [[f'`{name}`', meaning(name).meaning, meaning(name).unit,
                 number(value)]
                for name, value in systems.NOMINAL_PHYSICAL.items()]
        return [table(['name', 'meaning', 'unit', 'nominal value'], rows,
                      [10, 50, 15, 15])]


def _everywhere(labels):
    """The loops' labels, or 'all' where every loop of `LOOPS` is one."""
    return 'all' if len(labels) == len(LOOPS) else ', '.join(labels)


def signal_rows():
    """Every signal a loop of `LOOPS` takes or gives: its unit, meaning
    and the loops that have it."""
    from systems.loops.signals import SIGNALS
    order = list(SIGNALS)
    seen = {}
    for label, _, loop in loops():
        for name in [*loop.input_labels, *loop.output_labels]:
            seen.setdefault(name, []).append(label)
    missing = sorted(set(seen) - set(SIGNALS))
    if missing:
        raise ExtensionError(
            f"signal table: {missing} have no unit and meaning: add them "
            "to systems.loops.signals.SIGNALS")
    return [[f'`{name}`', SIGNALS[name].unit, SIGNALS[name].meaning,
             _everywhere(seen[name])]
            for name in sorted(seen, key=order.index)]


class SignalTable(Generated):
    """The loops' signals, with their units and meanings."""

    def generate(self):
        return [table(['signal', 'unit', 'meaning', 'in the loops'],
                      signal_rows(), [12, 12, 46, 30])]


class LoopList(Generated):
    """The loops of the tables: the code that builds each, its input,
    its outputs and how many states it has."""

    def generate(self):
        rows = [[label, f'`{code}`',
                 ', '.join(f'`{name}`' for name in loop.input_labels),
                 ', '.join(f'`{name}`' for name in loop.output_labels),
                 str(len(loop.state_labels))]
                for label, code, loop in loops()]
        return [table(['loop', 'built by', 'input', 'outputs', 'states'],
                      rows, [12, 30, 6, 44, 8])]


class StateTable(Generated):
    """The loops' states, block by block: each block with its states and
    the loops that hold it so."""

    def generate(self):
        from blocks.naming import leaf_blocks
        held = {}
        for label, _, loop in loops():
            blocks_ = leaf_blocks(loop.syslist)
            if len(loop.state_labels) != sum(len(b.state_labels)
                                             for b in blocks_):
                raise ExtensionError(f"state table: loop {label!r} has "
                                     "states no block holds")
            for block in blocks_:
                key = (block.name, tuple(block.state_labels))
                held.setdefault(key, []).append(label)
        rows = [[f'`{name}`', ', '.join(f'`{x}`' for x in states) or
                 '(none)', _everywhere(labels)]
                for (name, states), labels in held.items()]
        return [table(['block', 'states', 'in the loops'], rows,
                      [15, 50, 35])]


class NotebookToctree(SphinxDirective):
    """A toctree of the documents a glob matches, a sentence where none
    does (a folder of notebooks still empty; Sphinx's own glob warns, and
    its warnings fail the build)."""

    required_arguments = 1
    final_argument_whitespace = False
    option_spec = {'empty': directives.unchanged}

    def run(self):
        self.env.note_reread()          # a notebook added: listed anew
        matched = sorted(patfilter(self.env.found_docs, self.arguments[0]))
        if not matched:
            return [_inline(self.options.get('empty', 'None yet.'))]
        toctree = TocTree('toctree', [], {'maxdepth': 1},
                          StringList(matched), self.lineno,
                          self.content_offset, self.block_text, self.state,
                          self.state_machine)
        return toctree.run()


# -- the API reference's data ----------------------------------------------

@functools.cache
def _attribute_docs(module):
    from sphinx.pycode import ModuleAnalyzer
    try:
        return ModuleAnalyzer.for_module(module).find_attr_docs()
    except Exception:                 # noqa: BLE001 (no source: no comment)
        return {}


def defining_module(package, name):
    """The module of `package` whose ``#:`` comment documents `name`
    (None where none does)."""
    value = getattr(importlib.import_module(package), name)
    candidates = [where for where, owned in getattr(
        importlib.import_module(package), '_NAMES', {}).items()
        if name in owned]                           # the lazy face's own
    candidates += sorted(m for m in list(sys.modules)
                         if m == package or m.startswith(package + '.'))
    for where in candidates:
        module = importlib.import_module(where)
        if getattr(module, name, None) is value and \
                ('', name) in _attribute_docs(where):
            return where
    return None


def data_docstring(app, what, name, obj, options, lines):
    """A public constant's comment, from the module that defines it (not
    its type's docstring: a tuple's would say what a tuple is)."""
    if what != 'data' or '.' not in name:
        return
    package, _, attribute = name.rpartition('.')
    if package not in ('blocks', 'systems'):
        return
    where = defining_module(package, attribute)
    if where is None:
        raise ExtensionError(f"{name} has no #: comment in any module of "
                             f"{package}: document it where it is defined")
    lines[:] = [*_attribute_docs(where)[('', attribute)], '',
                f'Defined in `{where}`.']


# -- the notebooks' execution ------------------------------------------------

def polled_execution():
    """myst-nb's notebook execution with the tests' polled kernel
    client (`tests.kernel_client.KernelManager`)."""
    from myst_nb.core.execute import direct

    from tests.kernel_client import KernelManager
    run = direct.single_nb_execution
    if getattr(run, 'polled', False):
        return
    polled = functools.partial(run, kernel_manager_class=KernelManager)
    polled.polled = True
    direct.single_nb_execution = polled


# -- the executed notebooks, stamped for the tests ---------------------------

def _executed_folder(app):
    """Where myst-nb writes the notebooks it executed."""
    from pathlib import Path
    return Path(app.outdir).parent / 'jupyter_execute'


def stamp_begin(app, env, docnames):
    """Before the pages are read: remove the last build's stamp, note
    the sources' digest and the notebooks this build executes."""
    from pathlib import Path

    from tests.site_notebooks import remove_stamp, sources_digest
    remove_stamp(_executed_folder(app))
    app.interlaced_stamp = (sources_digest(), [
        Path(env.doc2path(name)).relative_to(app.srcdir) for name in docnames
        if str(env.doc2path(name)).endswith('.ipynb')])


def stamp_end(app, exception):
    """After a build that succeeded on unchanged sources: stamp its
    executed notebooks for the tests (`tests.site_notebooks`)."""
    from tests.site_notebooks import sources_digest, write_stamp
    begun = getattr(app, 'interlaced_stamp', None)
    if exception is None and begun is not None \
            and sources_digest() == begun[0]:
        write_stamp(_executed_folder(app), *begun)


# -- the notebooks read in parallel ------------------------------------------

def notebooks_apart():
    """Sphinx's parallel read (``-j``) with each notebook a chunk of its own,
    first: Sphinx cuts the sorted documents into runs, and the notebooks,
    sorted together, would all be executed in one process, one after the
    other, while the others sit idle."""
    import sphinx.builders
    from sphinx.util.parallel import make_chunks
    current = getattr(sphinx.builders, 'make_chunks', None)
    if current is None or getattr(current, 'notebooks_apart', False):
        return              # a Sphinx without the seam: read as it reads

    def chunks(docnames, nproc, maxbatch=10):
        notebooks = [name for name in docnames
                     if name.startswith('notebooks/')]
        rest = [name for name in docnames if not name.startswith('notebooks/')]
        return [[name] for name in notebooks] + (
            make_chunks(rest, nproc, maxbatch) if rest else [])
    chunks.notebooks_apart = True
    sphinx.builders.make_chunks = chunks


# -- file names of the API's pages -------------------------------------------

def case_distinct_names(app, config):
    """Page names that differ in more than case (`blocks.sampling` and
    `blocks.Sampling` would be one file on macOS or Windows)."""
    import blocks
    import systems
    mapping = dict(config.autosummary_filename_map)
    for package in (blocks, systems):
        seen = {}
        for name in package.__all__:
            full = f'{package.__name__}.{name}'
            lower = full.lower()
            if lower in seen:          # the lower-case one is renamed
                other = seen[lower]
                renamed = full if name[0].islower() else other
                kind = 'function' if callable(getattr(
                    package, renamed.rpartition('.')[2])) else 'data'
                mapping[renamed] = f'{renamed}-{kind}'
            seen[lower] = full
    config.autosummary_filename_map = mapping


def setup(app):
    app.add_directive('parameter-table', ParameterTable)
    app.add_directive('physical-table', PhysicalTable)
    app.add_directive('signal-table', SignalTable)
    app.add_directive('state-table', StateTable)
    app.add_directive('loop-list', LoopList)
    app.add_directive('notebook-toctree', NotebookToctree)
    app.connect('config-inited', case_distinct_names)
    app.connect('autodoc-process-docstring', data_docstring, priority=400)
    app.connect('env-before-read-docs', stamp_begin)
    app.connect('build-finished', stamp_end)
    polled_execution()
    notebooks_apart()
    return {'version': '1', 'parallel_read_safe': True,
            'parallel_write_safe': True}

