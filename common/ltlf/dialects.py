"""Other tools' LTLf syntaxes, read into :mod:`common.ltlf.syntax` (paper §IV-B).

Public formula sets are written for lydia/Spot/Lisa or for LTLf2DFA; the operators mean
the same except *next* (see :mod:`common.ltlf.semantics` for ours):

- strong next: ours ``X f``; lydia/Spot/Lisa ``X[!] f``; LTLf2DFA/flloat ``X f``;
- weak next: ours ``WX f``; lydia ``X f`` (and ``WX f``); LTLf2DFA ``WX f``;
- release: ``f R g``; Spot's ``f V g`` too;
- connectives: ``! & | -> <->``, and ``~ && || => <=>`` in both;
- constants: ``true false``, ``tt ff``, in any case;
- ``last`` (the last step): ``WX false``.

Atoms are lower-cased (``P1`` → ``p1``); two names that collide that way are an error.
Precedence is ours (the usual LTL one); the public sets parenthesise where the tools
differ. Every error is a :class:`~common.ltlf.parser.LtlfSyntaxError` on the original
text.
"""

from __future__ import annotations

import re
from typing import Literal

from common.ltlf.parser import LtlfSyntaxError, Token, end_offset, parse_tokens
from common.ltlf.syntax import Formula

Dialect = Literal["ours", "lydia", "ltlf2dfa"]
DIALECTS: tuple[Dialect, ...] = ("ours", "lydia", "ltlf2dfa")

_TOKEN = re.compile(
    r"(?P<ws>\s+)"
    r"|(?P<op><->|<=>|->|=>|&&|\|\||[!~&|()])"
    r"|(?P<strong>X\[!\])"
    r"|(?P<word>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<bad>.)",
    re.DOTALL,
)
_OPS = {"<=>": "<->", "=>": "->", "&&": "&", "||": "|", "~": "!"}
_CONSTANTS = {"true": "true", "tt": "true", "false": "false", "ff": "false"}
_COMMON_WORDS = {"F": "F", "G": "G", "U": "U", "R": "R", "W": "W", "V": "R", "WX": "WX"}
_NEXT = {"lydia": "WX", "ltlf2dfa": "X"}
#: Operators of Spot/LTLf2DFA without a counterpart here (strong release, past time).
_UNSUPPORTED = frozenset({"M", "O", "H", "Y", "S", "Z", "WY", "P"})


def tokenize_dialect(text: str, dialect: Dialect) -> list[Token]:
    """Tokens of ``text`` in our vocabulary, at their offsets in ``text``."""
    tokens: list[Token] = []
    atoms: dict[str, str] = {}
    for m in _TOKEN.finditer(text):
        kind, word, at = m.lastgroup, m.group(), m.start()
        if kind == "ws":
            continue
        if kind == "bad":
            raise LtlfSyntaxError(f"unexpected character {word!r}", text, at)
        if kind == "op":
            tokens.append(Token("op", _OPS.get(word, word), at))
        elif kind == "strong":
            tokens.append(Token("word", "X", at))
        elif word in _COMMON_WORDS:
            tokens.append(Token("word", _COMMON_WORDS[word], at))
        elif word == "X":
            tokens.append(Token("word", _NEXT[dialect], at))
        elif word.lower() in _CONSTANTS:
            tokens.append(Token("word", _CONSTANTS[word.lower()], at))
        elif word.lower() == "last":
            # last ≡ WX false, as a parenthesised group.
            tokens += [
                Token("op", "(", at),
                Token("word", "WX", at),
                Token("word", "false", at),
                Token("op", ")", at),
            ]
        elif word in _UNSUPPORTED:
            raise LtlfSyntaxError(f"operator {word!r} is not supported", text, at)
        else:
            name = word.lower()
            first = atoms.setdefault(name, word)
            if first != word:
                raise LtlfSyntaxError(
                    f"atoms {first!r} and {word!r} are the same in lower case", text, at
                )
            tokens.append(Token("word", name, at))
    tokens.append(Token("end", "", end_offset(text)))
    return tokens


def parse_dialect(text: str, dialect: Dialect) -> Formula:
    """Parse ``text`` written for ``dialect`` ("ours" is :func:`common.ltlf.parser.parse`)."""
    if dialect == "ours":
        from common.ltlf.parser import parse

        return parse(text)
    if dialect not in _NEXT:
        raise ValueError(f"unknown dialect {dialect!r}; one of {DIALECTS}")
    return parse_tokens(text, tokenize_dialect(text, dialect))
