"""Mission files (ARCHITECTURE.md §5): a YAML document per mission in ``missions/``.

::

    name: laundry
    description: Take the sheets from the washing machine and change the bed
      without bothering the people on the sofa.
    formula: F(wash & F bed) & G !sofa
    atoms:
      wash: {object: washing machine, dwell_s: 10}
      bed:  {object: bed, dwell_s: 90}
      sofa: {object: sofa}

Each atom is a proposition ℓ^λ_τ (paper §III): ``object`` is the category λ,
``dwell_s`` the time τ to stay within r_visit of an instance. Without ``dwell_s`` the
monitor uses τ_visit for atoms that occur positively in the formula's negation normal
form and 0 for those that only occur negated (paper §V "Mission monitoring"); see
:func:`atom_dwell_s`. A proposition needed both ways with different times is two atoms
on one object (the disjunctive family does this).

Family files (paper Table III) declare ``placeholders: [a, b, ...]`` and write ``{a}``
in ``object``, ``name`` or ``description``; :func:`load_mission` fills them per episode.
Every error is a :class:`MissionFileError` naming the file position.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import yaml

from common.ltlf.parser import LtlfSyntaxError, atom_offsets, line_column, parse
from common.ltlf.semantics import atom_polarity
from common.ltlf.syntax import Formula, atoms_of
from common.msgs import AtomSpec, MissionSpec

_TOP_KEYS = {"name", "description", "formula", "atoms", "placeholders"}
_ATOM_KEYS = {"object", "dwell_s"}
_ATOM_NAME = re.compile(r"[a-z_][a-z0-9_]*\Z")
_PLACEHOLDER = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)\}")


class MissionFileError(ValueError):
    """A mission file that cannot be used; the message starts with ``file:line:column``."""

    def __init__(self, source: str, line: int | None, column: int | None, message: str) -> None:
        self.source = source
        self.line = line
        self.column = column
        self.message = message
        where = source
        if line is not None:
            where += f":{line}"
            if column is not None:
                where += f":{column}"
        super().__init__(f"{where}: {message}")


def _err(source: str, node: yaml.Node | None, message: str) -> MissionFileError:
    if node is None:
        return MissionFileError(source, None, None, message)
    mark = node.start_mark
    return MissionFileError(source, mark.line + 1, mark.column + 1, message)


def _scalar_str(source: str, node: yaml.Node, what: str) -> str:
    if not isinstance(node, yaml.ScalarNode) or node.tag == "tag:yaml.org,2002:null":
        raise _err(source, node, f"{what} must be a string")
    return str(node.value)


def _fill(text: str, values: Mapping[str, str]) -> str:
    return _PLACEHOLDER.sub(lambda m: values.get(m.group(1), m.group(0)), text)


def parse_mission(
    text: str, source: str = "<string>", placeholders: Mapping[str, str] | None = None
) -> MissionSpec:
    """Parse and check a mission document (see the module docstring)."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        column = mark.column + 1 if mark is not None else None
        raise MissionFileError(source, line, column, f"invalid YAML: {exc.problem}") from exc
    except yaml.YAMLError as exc:
        raise MissionFileError(source, None, None, f"invalid YAML: {exc}") from exc
    if not isinstance(root, yaml.MappingNode):
        raise _err(source, root, "a mission file is a mapping with name, formula and atoms")

    fields: dict[str, tuple[yaml.Node, yaml.Node]] = {}
    for key_node, value_node in root.value:
        key = _scalar_str(source, key_node, "a key")
        if key not in _TOP_KEYS:
            raise _err(source, key_node, f"unknown key {key!r} (expected {sorted(_TOP_KEYS)})")
        if key in fields:
            raise _err(source, key_node, f"duplicate key {key!r}")
        fields[key] = (key_node, value_node)
    for required in ("name", "formula", "atoms"):
        if required not in fields:
            raise _err(source, root, f"missing key {required!r}")

    declared: list[str] = []
    if "placeholders" in fields:
        node = fields["placeholders"][1]
        if not isinstance(node, yaml.SequenceNode):
            raise _err(source, node, "placeholders must be a list of names, e.g. [a, b]")
        declared = [_scalar_str(source, item, "a placeholder") for item in node.value]
    given = dict(placeholders or {})
    unknown = sorted(set(given) - set(declared))
    if unknown:
        node = fields["placeholders"][0] if "placeholders" in fields else root
        raise _err(source, node, f"unknown placeholders {unknown} (this file declares {declared})")
    unfilled = [p for p in declared if not given.get(p)]
    if unfilled:
        example = ",".join(f"{p}=..." for p in unfilled)
        raise _err(
            source,
            fields["placeholders"][0],
            f"placeholders {unfilled} are not filled (give them, e.g. --placeholders {example})",
        )

    name = _fill(_scalar_str(source, fields["name"][1], "name"), given)
    description = ""
    if "description" in fields:
        description = _fill(_scalar_str(source, fields["description"][1], "description"), given)
    formula_node = fields["formula"][1]
    formula_text = _scalar_str(source, formula_node, "formula")

    atoms_node = fields["atoms"][1]
    if not isinstance(atoms_node, yaml.MappingNode) or not atoms_node.value:
        raise _err(
            source, atoms_node, "atoms must be a non-empty mapping name -> {object, dwell_s}"
        )
    atoms: dict[str, AtomSpec] = {}
    atom_nodes: dict[str, yaml.Node] = {}
    for key_node, value_node in atoms_node.value:
        atom = _scalar_str(source, key_node, "an atom name")
        if not _ATOM_NAME.match(atom):
            raise _err(source, key_node, f"atom name {atom!r} must match [a-z_][a-z0-9_]*")
        if atom in atoms:
            raise _err(source, key_node, f"duplicate atom {atom!r}")
        atoms[atom] = _atom_spec(source, atom, value_node, given)
        atom_nodes[atom] = key_node

    formula = _parse_formula(source, formula_node, formula_text)
    used = atoms_of(formula)
    offsets = atom_offsets(formula_text)
    for atom in used:
        if atom not in atoms:
            line, column = line_column(formula_text, offsets[atom])
            raise _err(
                source,
                formula_node,
                f"formula line {line}, column {column}: atom {atom!r} is not declared in atoms",
            )
    for atom, node in atom_nodes.items():
        if atom not in used:
            raise _err(source, node, f"atom {atom!r} is declared but the formula does not use it")
    ordered = {a: atoms[a] for a in used}
    return MissionSpec(name=name, description=description, formula=formula_text, atoms=ordered)


def _atom_spec(source: str, atom: str, node: yaml.Node, given: Mapping[str, str]) -> AtomSpec:
    if isinstance(node, yaml.ScalarNode) and node.tag == "tag:yaml.org,2002:str":
        obj_node: yaml.Node = node
        dwell_node: yaml.Node | None = None
    elif isinstance(node, yaml.MappingNode):
        parts: dict[str, yaml.Node] = {}
        for k, v in node.value:
            key = _scalar_str(source, k, "a key")
            if key not in _ATOM_KEYS:
                raise _err(source, k, f"atom {atom!r}: unknown key {key!r} (object, dwell_s)")
            parts[key] = v
        if "object" not in parts:
            raise _err(source, node, f"atom {atom!r} needs an object category")
        obj_node, dwell_node = parts["object"], parts.get("dwell_s")
    else:
        raise _err(source, node, f"atom {atom!r} must be {{object: ..., dwell_s: ...}}")
    category = _fill(_scalar_str(source, obj_node, f"atom {atom!r} object"), given)
    left = _PLACEHOLDER.findall(category)
    if left:
        raise _err(source, obj_node, f"atom {atom!r}: placeholder {left[0]!r} is not declared")
    category = " ".join(category.split()).lower()
    if not category:
        raise _err(source, obj_node, f"atom {atom!r}: empty object category")
    dwell: float | None = None
    if dwell_node is not None:
        try:
            dwell = float(_scalar_str(source, dwell_node, "dwell_s"))
        except ValueError as exc:
            raise _err(source, dwell_node, f"atom {atom!r}: dwell_s must be a number") from exc
        if not dwell >= 0.0:
            raise _err(source, dwell_node, f"atom {atom!r}: dwell_s must be >= 0 seconds")
    return AtomSpec(object=category, dwell_s=dwell)


def _parse_formula(source: str, node: yaml.Node, text: str) -> Formula:
    try:
        return parse(text)
    except LtlfSyntaxError as exc:
        raise _err(source, node, f"formula {exc}") from exc


def load_mission(path: str | Path, placeholders: Mapping[str, str] | None = None) -> MissionSpec:
    """Read a mission file; ``placeholders`` fills a family file's ``{a}`` etc."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise MissionFileError(str(p), None, None, f"cannot read: {exc.strerror}") from exc
    return parse_mission(text, str(p), placeholders)


def declared_placeholders(path: str | Path) -> tuple[str, ...]:
    """The placeholders a mission file declares (empty for a concrete mission, and for a
    file that cannot be read or parsed: :func:`load_mission` says what is wrong)."""
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return ()
    if isinstance(data, dict) and isinstance(data.get("placeholders"), list):
        return tuple(str(p) for p in data["placeholders"])
    return ()


def parse_placeholders(text: str) -> dict[str, str]:
    """``"a=fridge,b=dining table"`` -> ``{"a": "fridge", "b": "dining table"}``."""
    out: dict[str, str] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, sep, value = part.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ValueError(f"placeholder {part!r} is not name=category")
        out[key.strip()] = value.strip()
    return out


def mission_formula(spec: MissionSpec) -> Formula:
    """The parsed formula of a spec, checked against its atoms (ValueError otherwise)."""
    formula = parse(spec.formula)
    missing = [a for a in atoms_of(formula) if a not in spec.atoms]
    if missing:
        raise ValueError(f"mission {spec.name!r}: atoms {missing} are not declared")
    return formula


def atom_dwell_s(spec: MissionSpec, tau_visit_s: float) -> dict[str, float]:
    """τ per atom: the file's ``dwell_s``, else τ_visit if the atom occurs positively in
    the NNF, else 0 (it only occurs negated: a constraint that binds on entry)."""
    polarity = atom_polarity(mission_formula(spec))
    out: dict[str, float] = {}
    for atom, a in spec.atoms.items():
        if a.dwell_s is not None:
            out[atom] = a.dwell_s
        else:
            positive, _ = polarity.get(atom, (True, False))
            out[atom] = tau_visit_s if positive else 0.0
    return out


def effective_atoms(spec: MissionSpec, tau_visit_s: float) -> dict[str, AtomSpec]:
    """The spec's atoms with the dwell of :func:`atom_dwell_s` filled in (``DfaMsg``)."""
    dwell = atom_dwell_s(spec, tau_visit_s)
    return {atom: AtomSpec(object=a.object, dwell_s=dwell[atom]) for atom, a in spec.atoms.items()}


def one_object_symbols(
    spec: MissionSpec, dwell_s: Mapping[str, float]
) -> tuple[frozenset[str], ...]:
    """The symbols a robot can produce when it is near one object category at a time.

    Near category λ for long enough for an atom of dwell τ, every atom on λ with dwell
    <= τ is true too (staying 5 s at the fridge means being near it). One symbol per
    (category, dwell level), and the empty symbol. For the DFA analysis (``symbols=``).
    """
    by_category: dict[str, list[str]] = {}
    for atom, a in spec.atoms.items():
        by_category.setdefault(a.object, []).append(atom)
    out: list[frozenset[str]] = [frozenset()]
    for atoms in by_category.values():
        for level in sorted({dwell_s[x] for x in atoms}):
            out.append(frozenset(x for x in atoms if dwell_s[x] <= level))
    return tuple(dict.fromkeys(out))
