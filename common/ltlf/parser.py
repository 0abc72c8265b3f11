"""Parser of the mission formula syntax (ARCHITECTURE.md §5).

Grammar, loosest binding first (the usual LTL precedence, as in LTLf2DFA and Spot)::

    iff     := imp ('<->' imp)*            left-associative
    imp     := or ('->' imp)?              right-associative
    or      := and ('|' and)*              one n-ary node
    and     := binary ('&' binary)*        one n-ary node
    binary  := unary (('U' | 'R' | 'W') binary)?   right-associative
    unary   := ('!' | 'F' | 'G' | 'X' | 'WX') unary | primary
    primary := atom | 'true' | 'false' | '(' iff ')'

Atoms are lower-case identifiers (``[a-z_][a-z0-9_]*``); upper-case words are reserved
for operators, so ``Fa`` is an error rather than a silent atom. Every error is a
:class:`LtlfSyntaxError` naming the line and column (1-based) with a caret under it;
line breaks are those of :meth:`str.splitlines` (``\\n``, ``\\r\\n``, ``\\r``, U+2028 ...).

The parser is an operator-precedence parser over explicit stacks: nesting depth costs
memory, not Python recursion, so no input raises anything but :class:`LtlfSyntaxError`.
Other concrete syntaxes (lydia, LTLf2DFA) reuse it through :mod:`common.ltlf.dialects`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from common.ltlf.syntax import (
    Always,
    And,
    Atom,
    Eventually,
    FalseF,
    Formula,
    Iff,
    Implies,
    Next,
    Not,
    Or,
    Release,
    TrueF,
    Until,
    WeakNext,
    WeakUntil,
)

_UNARY: dict[str, type[Next | WeakNext | Eventually | Always]] = {
    "X": Next,
    "WX": WeakNext,
    "F": Eventually,
    "G": Always,
}
_TEMPORAL_BINARY: dict[str, type[Until | Release | WeakUntil]] = {
    "U": Until,
    "R": Release,
    "W": WeakUntil,
}
#: Binary operators: precedence (higher binds tighter) and associativity.
_BINARY_PREC = {"<->": 0, "->": 1, "|": 2, "&": 3, "U": 4, "R": 4, "W": 4}
_RIGHT_ASSOC = frozenset({"->", "U", "R", "W"})
_NARY = frozenset({"&", "|"})

_TOKEN = re.compile(
    r"(?P<ws>\s+)|(?P<op><->|->|[!&|()])|(?P<word>[A-Za-z_][A-Za-z0-9_]*)|(?P<bad>.)",
    re.DOTALL,
)
_ATOM = re.compile(r"[a-z_][a-z0-9_]*\Z")
#: The line breaks of ``str.splitlines``.
_LINE_BREAK = re.compile(r"\r\n|[\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029]")
KEYWORDS = frozenset({"true", "false", *_UNARY, *_TEMPORAL_BINARY})


class LtlfSyntaxError(ValueError):
    """A formula that does not parse. ``line``/``column`` are 1-based."""

    def __init__(self, message: str, text: str, offset: int) -> None:
        self.message = message
        self.text = text
        self.offset = max(0, min(offset, len(text)))
        self.line, self.column = line_column(text, self.offset)
        super().__init__(self.render())

    def render(self) -> str:
        """``line L, column C: message`` then the offending line and a caret under it."""
        start = self.offset - (self.column - 1)
        brk = _LINE_BREAK.search(self.text, start)
        source_line = self.text[start : brk.start() if brk else len(self.text)]
        caret = " " * (self.column - 1) + "^"
        return f"line {self.line}, column {self.column}: {self.message}\n  {source_line}\n  {caret}"


def line_column(text: str, offset: int) -> tuple[int, int]:
    """1-based (line, column) of character ``offset`` in ``text`` (``splitlines`` breaks)."""
    line, start = 1, 0
    for m in _LINE_BREAK.finditer(text, 0, offset):
        line += 1
        start = m.end()
    return line, offset - start + 1


def end_offset(text: str) -> int:
    """Where "the end of the formula" is reported: after its last visible character and
    the spaces that follow it on that line (not on the empty line after a final newline)."""
    j = len(text.rstrip())
    while j < len(text) and text[j] in " \t":
        j += 1
    return j


@dataclass(frozen=True)
class Token:
    kind: str  # "op", "word", "end"
    text: str
    offset: int


def tokenize(text: str) -> list[Token]:
    """Split ``text`` into tokens; unknown characters raise :class:`LtlfSyntaxError`."""
    tokens: list[Token] = []
    for m in _TOKEN.finditer(text):
        kind = m.lastgroup
        if kind == "ws":
            continue
        if kind == "bad":
            raise LtlfSyntaxError(f"unexpected character {m.group()!r}", text, m.start())
        assert kind is not None
        tokens.append(Token(kind, m.group(), m.start()))
    tokens.append(Token("end", "", end_offset(text)))
    return tokens


def atom_offsets(text: str) -> dict[str, int]:
    """Offset of the first occurrence of each atom in ``text`` (for error messages)."""
    found: dict[str, int] = {}
    for tok in tokenize(text):
        if tok.kind == "word" and tok.text not in KEYWORDS:
            found.setdefault(tok.text, tok.offset)
    return found


@dataclass
class _Pending:
    """An operator waiting on the parser's stack (``n``: operands collected so far)."""

    kind: str  # "(", "pre" or "bin"
    sym: str
    tok: Token
    n: int = 0


def _build(op: str, operands: list[Formula]) -> Formula:
    if op == "&":
        return And(*operands)
    if op == "|":
        return Or(*operands)
    left, right = operands
    if op == "->":
        return Implies(left, right)
    if op == "<->":
        return Iff(left, right)
    return _TEMPORAL_BINARY[op](left, right)


def parse_tokens(text: str, tokens: Sequence[Token]) -> Formula:
    """Parse a token list of ``text`` (ending with an ``end`` token)."""

    def error(message: str, tok: Token) -> LtlfSyntaxError:
        return LtlfSyntaxError(message, text, tok.offset)

    if tokens[0].kind == "end":
        raise error("empty formula", tokens[0])
    operands: list[Formula] = []
    # Pending operators, innermost last: an open parenthesis ("("), a prefix operator
    # waiting for its operand ("pre") or a binary/n-ary operator whose operands so far
    # are on the operand stack ("bin").
    ops: list[_Pending] = []

    def reduce_top() -> None:
        entry = ops.pop()
        args = operands[-entry.n :]
        del operands[-entry.n :]
        operands.append(_build(entry.sym, args))

    def complete_operand(f: Formula) -> None:
        # Prefix operators bind tighter than every binary one: apply them at once.
        while ops and ops[-1].kind == "pre":
            sym = ops.pop().sym
            f = Not(f) if sym == "!" else _UNARY[sym](f)
        operands.append(f)

    def open_paren() -> Token | None:
        for entry in reversed(ops):
            if entry.kind == "(":
                return entry.tok
        return None

    i = 0
    expect_operand = True
    while True:
        tok = tokens[i]
        i += 1
        if expect_operand:
            if tok.text == "!" or (tok.kind == "word" and tok.text in _UNARY):
                ops.append(_Pending("pre", tok.text, tok))
            elif tok.text == "(":
                if tokens[i].text == ")":
                    raise error("empty parentheses", tokens[i])
                ops.append(_Pending("(", "(", tok))
            elif tok.kind == "word":
                if tok.text == "true":
                    complete_operand(TrueF())
                elif tok.text == "false":
                    complete_operand(FalseF())
                elif tok.text in _TEMPORAL_BINARY:
                    raise error(f"binary operator {tok.text!r} needs a left operand", tok)
                elif not _ATOM.match(tok.text):
                    raise error(
                        f"unknown operator {tok.text!r}: atoms are lower-case and operators "
                        "(F G X WX U R W) stand apart from them",
                        tok,
                    )
                else:
                    complete_operand(Atom(tok.text))
                expect_operand = False
            elif tok.kind == "end":
                raise error("formula ends where an operand is expected", tok)
            elif tok.text == ")":
                raise error("unexpected ')' where an operand is expected", tok)
            else:
                raise error(f"operator {tok.text!r} needs a left operand", tok)
            continue

        # An operand is complete: an operator, ')' or the end must follow.
        sym = tok.text
        if sym in _BINARY_PREC and (tok.kind == "op" or sym in _TEMPORAL_BINARY):
            prec = _BINARY_PREC[sym]
            while ops and ops[-1].kind == "bin":
                top_sym = ops[-1].sym
                top_prec = _BINARY_PREC[top_sym]
                if top_prec > prec or (top_prec == prec and sym not in _RIGHT_ASSOC):
                    if top_sym == sym and sym in _NARY:
                        break
                    reduce_top()
                else:
                    break
            top = ops[-1] if ops else None
            if top is not None and top.kind == "bin" and top.sym == sym and sym in _NARY:
                top.n += 1
            else:
                ops.append(_Pending("bin", sym, tok, 2))
            expect_operand = True
        elif sym == ")" and tok.kind == "op":
            while ops and ops[-1].kind == "bin":
                reduce_top()
            if not ops:
                raise error("unmatched ')' after a complete formula", tok)
            ops.pop()  # the "(" (prefix operators never sit above a complete operand)
            complete_operand(operands.pop())
        elif tok.kind == "end":
            while ops and ops[-1].kind == "bin":
                reduce_top()
            if ops:
                paren = open_paren()
                assert paren is not None
                raise error("'(' is never closed", paren)
            assert len(operands) == 1
            return operands[0]
        elif open_paren() is not None:
            raise error(f"expected ')' but found {tok.text!r}", tok)
        else:
            raise error(f"unexpected {tok.text!r} after a complete formula", tok)


def parse(text: str) -> Formula:
    """Parse an LTLf formula; raises :class:`LtlfSyntaxError` with line and column."""
    if not isinstance(text, str):
        raise TypeError(f"a formula is text, not {type(text).__name__}")
    return parse_tokens(text, tokenize(text))
