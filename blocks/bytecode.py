"""What a code object itself fixes: bytecode, constants, names read.

Computed once per code object (`code_of`), for `blocks.identity`.
"""

import dis
import hashlib
import json
import types

__all__ = ['Code', 'code_of', 'constant', 'text_digest']

_CODES = {}


def text_digest(text):
    """The SHA-256 hex digest of a text (its UTF-8 bytes)."""
    return hashlib.sha256(text.encode()).hexdigest()


def constant(value):
    """A code constant (immutable by construction) as a structure."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        return ['i', str(value)]
    if isinstance(value, float):
        return ['f', value.hex()]
    if isinstance(value, complex):
        return ['c', value.real.hex(), value.imag.hex()]
    if isinstance(value, bytes):
        return ['b', hashlib.sha256(value).hexdigest()]
    if isinstance(value, tuple):
        return ['t', [constant(item) for item in value]]
    if isinstance(value, frozenset):
        return ['fs', sorted((constant(item) for item in value),
                             key=json.dumps)]
    if isinstance(value, types.CodeType):
        return code_of(value).structure
    if value is Ellipsis:
        return ['...']
    return ['const', type(value).__qualname__, repr(value)]


class Code:
    """What a code object itself fixes (computed once per code object).

    ``structure``: its bytecode, constants and layout; ``names``: every
    name it and its nested code read (candidates for globals and module
    attributes, identifier-like string constants included, for
    ``getattr(module, 'name')``); ``imports``: modules it imports.
    """

    def __init__(self, code):
        self.structure = [
            'code', code.co_name, hashlib.sha256(code.co_code).hexdigest(),
            [constant(c) for c in code.co_consts], list(code.co_names),
            list(code.co_varnames), list(code.co_freevars),
            list(code.co_cellvars), code.co_argcount,
            code.co_posonlyargcount, code.co_kwonlyargcount, code.co_flags]
        names, imports = set(code.co_names), set()
        for const in code.co_consts:
            if isinstance(const, types.CodeType):
                nested = code_of(const)
                names |= nested.names
                imports |= set(nested.imports)
            elif isinstance(const, str) and const.isidentifier():
                names.add(const)
        for instruction in dis.get_instructions(code):
            if instruction.opname == 'IMPORT_NAME':
                imports.add(instruction.argval)
        self.names = frozenset(names)
        self.sorted_names = tuple(sorted(names))
        self.imports = tuple(sorted(imports))
        self.digest = text_digest(json.dumps(self.structure))


def code_of(code):
    found = _CODES.get(code)
    if found is None:
        found = _CODES[code] = Code(code)
    return found
