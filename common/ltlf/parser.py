"""Parser of the mission formula syntax (ARCHITECTURE.md §5).

Grammar, loosest binding first (the usual LTL precedence, as in LTLf2DFA and Spot)::

    iff     := imp ('<->' imp)*            left-associative
    imp     := or ('->' imp)?              right-associative
    or      := and ('|' and)*
    and     := binary ('&' binary)*
    binary  := unary (('U' | 'R' | 'W') binary)?   right-associative
    unary   := ('!' | 'F' | 'G' | 'X' | 'WX') unary | primary
    primary := atom | 'true' | 'false' | '(' iff ')'

Atoms are lower-case identifiers (``[a-z_][a-z0-9_]*``); upper-case words are reserved
for operators, so ``Fa`` is an error rather than a silent atom. Every error is a
:class:`LtlfSyntaxError` naming the line and column (1-based) with a caret under it.
"""

from __future__ import annotations

import re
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

_TOKEN = re.compile(
    r"(?P<ws>\s+)|(?P<op><->|->|[!&|()])|(?P<word>[A-Za-z_][A-Za-z0-9_]*)|(?P<bad>.)",
    re.DOTALL,
)
_ATOM = re.compile(r"[a-z_][a-z0-9_]*\Z")
KEYWORDS = frozenset({"true", "false", *_UNARY, *_TEMPORAL_BINARY})


class LtlfSyntaxError(ValueError):
    """A formula that does not parse. ``line``/``column`` are 1-based."""

    def __init__(self, message: str, text: str, offset: int) -> None:
        self.message = message
        self.text = text
        self.offset = offset
        self.line, self.column = line_column(text, offset)
        super().__init__(self.render())

    def render(self) -> str:
        """``line L, column C: message`` then the offending line and a caret under it."""
        source_line = self.text.splitlines()[self.line - 1] if self.text.strip() else ""
        caret = " " * (self.column - 1) + "^"
        return f"line {self.line}, column {self.column}: {self.message}\n  {source_line}\n  {caret}"


def line_column(text: str, offset: int) -> tuple[int, int]:
    """1-based (line, column) of character ``offset`` in ``text``."""
    line = text.count("\n", 0, offset) + 1
    start = text.rfind("\n", 0, offset) + 1
    return line, offset - start + 1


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
    tokens.append(Token("end", "", len(text)))
    return tokens


def atom_offsets(text: str) -> dict[str, int]:
    """Offset of the first occurrence of each atom in ``text`` (for error messages)."""
    found: dict[str, int] = {}
    for tok in tokenize(text):
        if tok.kind == "word" and tok.text not in KEYWORDS:
            found.setdefault(tok.text, tok.offset)
    return found


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = tokenize(text)
        self.i = 0

    def peek(self) -> Token:
        return self.tokens[self.i]

    def take(self) -> Token:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def error(self, message: str, tok: Token) -> LtlfSyntaxError:
        return LtlfSyntaxError(message, self.text, tok.offset)

    def parse(self) -> Formula:
        if self.peek().kind == "end":
            raise self.error("empty formula", self.peek())
        f = self.iff()
        tok = self.peek()
        if tok.kind != "end":
            what = "unmatched ')'" if tok.text == ")" else f"unexpected {tok.text!r}"
            raise self.error(f"{what} after a complete formula", tok)
        return f

    def iff(self) -> Formula:
        f = self.imp()
        while self.peek().text == "<->":
            self.take()
            f = Iff(f, self.imp())
        return f

    def imp(self) -> Formula:
        f = self.or_()
        if self.peek().text == "->":
            self.take()
            return Implies(f, self.imp())
        return f

    def or_(self) -> Formula:
        f = self.and_()
        while self.peek().text == "|":
            self.take()
            f = Or(f, self.and_())
        return f

    def and_(self) -> Formula:
        f = self.binary()
        while self.peek().text == "&":
            self.take()
            f = And(f, self.binary())
        return f

    def binary(self) -> Formula:
        f = self.unary()
        tok = self.peek()
        if tok.kind == "word" and tok.text in _TEMPORAL_BINARY:
            self.take()
            return _TEMPORAL_BINARY[tok.text](f, self.binary())
        return f

    def unary(self) -> Formula:
        tok = self.peek()
        if tok.text == "!":
            self.take()
            return Not(self.unary())
        if tok.kind == "word" and tok.text in _UNARY:
            self.take()
            return _UNARY[tok.text](self.unary())
        return self.primary()

    def primary(self) -> Formula:
        tok = self.take()
        if tok.text == "(":
            if self.peek().text == ")":
                raise self.error("empty parentheses", self.peek())
            f = self.iff()
            close = self.peek()
            if close.text != ")":
                if close.kind == "end":
                    raise self.error("'(' is never closed", tok)
                raise self.error(f"expected ')' but found {close.text!r}", close)
            self.take()
            return f
        if tok.kind == "word":
            if tok.text == "true":
                return TrueF()
            if tok.text == "false":
                return FalseF()
            if tok.text in _TEMPORAL_BINARY:
                raise self.error(f"binary operator {tok.text!r} needs a left operand", tok)
            if not _ATOM.match(tok.text):
                raise self.error(
                    f"unknown operator {tok.text!r}: atoms are lower-case and operators "
                    "(F G X WX U R W) stand apart from them",
                    tok,
                )
            return Atom(tok.text)
        if tok.kind == "end":
            raise self.error("formula ends where an operand is expected", tok)
        if tok.text == ")":
            raise self.error("unexpected ')' where an operand is expected", tok)
        raise self.error(f"operator {tok.text!r} needs a left operand", tok)


def parse(text: str) -> Formula:
    """Parse an LTLf formula; raises :class:`LtlfSyntaxError` with line and column."""
    return _Parser(text).parse()
