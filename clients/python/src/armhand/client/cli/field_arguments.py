"""Command-line arguments from the fields of a command struct, chosen by each field's type.

A field becomes one argparse argument; the words given become the field's value by a
conversion picked from the field's msgspec type (never from the op's name), so a new op in
the schema gets its arguments with no edit here:

  bool, required                 positional on|off (also 1|0, true|false)
  bool with a default            --name (the opposite of the default; --no-name if that is true)
  Literal                        its values as choices
  int, float, str                the word; numbers within the bounds the schema declares
  position target                a variable name (P1, P1*P3, P_CURR), 6 numbers (x y z a b c) or
    (str | vector | 4x4)         16 (a 4x4 row by row); as separate words, or one with commas
  joint target (str | numbers)   a variable name (J1) or the joint angles
  list of numbers                the numbers (a fixed length is checked)
  list of targets                one word per target ("300 0 400 180 0 180", or with commas)
  matrix (list of rows)          rows x columns numbers row by row, or a JSON/TOML file that
                                 holds the field (- reads it from standard input); `nan` is
                                 "no value" where the field allows it
  map                            KEY=VALUE words
  anything else                  one JSON word

A required field is positional and an optional one an `--option`, except that the op's first
field taking several words is positional either way (`set-position P1 300 0 400 180 0 180`,
`set-position P0 --current`). A field named `timeout_s` (the op's own wait) is also set by
`--timeout`: the reply wait follows from it.

Hints for the few fields that read better otherwise live in the field's
`Meta(extra={"cli": HINT})` (a word or a tuple of them): "positional" (an optional scalar
taken as an optional trailing word, as accel's dec) and "upper" (the word is upper-cased: MELFA
names are case-insensitive and the wire takes upper case)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import msgspec
import msgspec.inspect as mi

from armhand.client.cli.words import json_word, matrix, number_list, on_off, pairs, parse_target

UNSET: Any = object()  # the field was not given: the struct's default applies
HINTS = frozenset({"positional", "upper"})


@dataclass(frozen=True)
class FieldArgument:
    """One struct field as one argparse argument, and how its parsed words become the value."""

    name: str
    flags: tuple[str, ...]  # empty for a positional
    options: dict[str, Any]
    convert: Callable[[Any], Any] = field(repr=False)

    @property
    def dest(self) -> str:
        return f"field_{self.name}"  # apart from the command line's own options (--json, --prefix ...)

    @property
    def variadic(self) -> bool:
        return self.options.get("nargs") in ("*", "+") or isinstance(self.options.get("nargs"), int)

    def add_to(self, parser: argparse.ArgumentParser) -> None:
        if self.flags:
            parser.add_argument(*self.flags, dest=self.dest, **self.options)
        else:
            parser.add_argument(self.dest, **self.options)

    def value(self, args: argparse.Namespace) -> Any:
        given = getattr(args, self.dest, None)
        if given is None or given == []:
            return UNSET
        return self.convert(given)


@dataclass(frozen=True)
class _Field:
    """A field's type without its wrappers: metadata and `| None`."""

    type: Any
    nullable: bool
    description: str
    hints: frozenset[str]


def _unwrap(kind: Any) -> _Field:
    nullable, words, hints = False, list[str](), set[str]()
    while True:
        if isinstance(kind, mi.Metadata):
            described = (kind.extra_json_schema or {}).get("description")
            if described:
                words.append(described)
            hint = (kind.extra or {}).get("cli")
            hints.update((hint,) if isinstance(hint, str) else hint or ())
            if not hints <= HINTS:
                raise ValueError(f"unknown command-line hint {sorted(hints - HINTS)}; known: {sorted(HINTS)}")
            kind = kind.type
        elif isinstance(kind, mi.UnionType) and any(isinstance(t, mi.NoneType) for t in kind.types):
            nullable = True
            rest = tuple(t for t in kind.types if not isinstance(t, mi.NoneType))
            kind = rest[0] if len(rest) == 1 else mi.UnionType(types=rest)
        else:
            return _Field(kind, nullable, "; ".join(dict.fromkeys(words)), frozenset(hints))


def field_arguments(struct: type, *, skip: frozenset[str] = frozenset()) -> tuple[FieldArgument, ...]:
    """The arguments of every field of `struct` but those in `skip`, in field order."""
    described = mi.type_info(struct)
    if not isinstance(described, mi.StructType):
        raise TypeError(f"{struct!r} is not a msgspec struct")
    arguments: list[FieldArgument] = []
    taken_variadic = False
    for info in described.fields:
        if info.name in skip:
            continue
        argument = _argument(info, positional_variadic=not taken_variadic)
        taken_variadic = taken_variadic or (argument.variadic and not argument.flags)
        arguments.append(argument)
    return tuple(arguments)


def _argument(info: Any, *, positional_variadic: bool) -> FieldArgument:
    f = _unwrap(info.type)
    required = info.required
    default = info.default
    option = "--" + info.name.replace("_", "-")
    flags = (option, "--timeout") if info.name == "timeout_s" else (option,)

    def made(positional: bool, options: dict[str, Any], convert: Callable[[Any], Any]) -> FieldArgument:
        if positional:  # argparse names a positional by its metavar in messages (else by the dest)
            choices = options.get("choices")
            options.setdefault("metavar", "|".join(choices) if choices else info.name.upper())
            return FieldArgument(info.name, (), options, convert)
        if "choices" not in options:
            options.setdefault("metavar", info.name.upper())
        if required:
            options["required"] = True
        elif default not in (None, msgspec.NODEFAULT):
            options["help"] = f"{options.get('help') or ''} (default {default})".strip()
        return FieldArgument(info.name, flags, options, convert)

    t = f.type
    if isinstance(t, mi.BoolType):
        if required:
            return made(True, {"type": on_off, "metavar": "on|off", "help": f.description or None}, _same)
        if default is True:
            off = "--no-" + info.name.replace("_", "-")
            return FieldArgument(info.name, (off,), {"action": "store_false", "default": None,
                                                     "help": f.description or None}, _same)
        return FieldArgument(info.name, flags, {"action": "store_true", "default": None,
                                                "help": f.description or None}, lambda v: True if v else UNSET)
    scalar = _scalar(t, f.hints)
    if scalar is not None:
        parse, extra = scalar
        options = {"type": parse, "help": f.description or None, **extra}
        if not required and "positional" in f.hints:
            options["nargs"] = "?"
        return made(required or "positional" in f.hints, options, _same)
    words = _words(t, info.name)
    if words is not None:
        nargs, convert, what = words
        positional = required or positional_variadic
        options = {
            "nargs": "*" if positional and not required else nargs,  # a positional that may be left out
            "metavar": info.name.upper(),
            "help": "; ".join(p for p in (f.description, what) if p),
        }
        return made(positional, options, convert)
    return made(required, {"help": "; ".join(p for p in (f.description, "one JSON value") if p)}, json_word)


def _same(value: Any) -> Any:
    return value


# -- scalars: one word ------------------------------------------------------------------------


def _scalar(t: Any, hints: frozenset[str]) -> tuple[Callable[[str], Any], dict[str, Any]] | None:
    if isinstance(t, mi.LiteralType):
        spelled = {str(v): v for v in t.values}  # the word of an int literal is its digits
        return (lambda text: spelled.get(text, text)), {"choices": t.values}
    if isinstance(t, mi.IntType | mi.FloatType):
        return _number(t), {}
    if isinstance(t, mi.StrType):
        return ((str.upper if "upper" in hints else str), {})
    return None


def _number(t: Any) -> Callable[[str], float | int]:
    integer = isinstance(t, mi.IntType)

    def parse(text: str) -> float | int:
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if integer else 'a number'}") from None
        if not _within(t, value):
            raise argparse.ArgumentTypeError(f"{text} is outside {_bounds(t)}")
        return value

    parse.__name__ = "integer" if integer else "number"  # argparse names the type in its messages
    return parse


def _within(t: Any, value: float) -> bool:
    if isinstance(value, float) and math.isnan(value):
        return True  # the schema says whether "no value" is accepted here
    return not ((t.ge is not None and value < t.ge) or (t.gt is not None and value <= t.gt)
                or (t.le is not None and value > t.le) or (t.lt is not None and value >= t.lt))


def _bounds(t: Any) -> str:
    if t.ge is not None and t.le is not None:
        return f"{t.ge}..{t.le}"
    parts = [f"{sign} {v}" for sign, v in ((">=", t.ge), (">", t.gt), ("<=", t.le), ("<", t.lt)) if v is not None]
    return " and ".join(parts)


# -- fields taking several words --------------------------------------------------------------


def _is_number(t: Any) -> bool:
    f = _unwrap(t)
    return isinstance(f.type, mi.IntType | mi.FloatType)


def _target_kind(t: Any) -> str | None:
    """"pose" (a name, a vector or a 4x4), "joints" (a name or numbers), or None."""
    if not isinstance(t, mi.UnionType) or len(t.types) != 2:
        return None
    text = [u for u in t.types if isinstance(u, mi.StrType)]
    lists = [u for u in t.types if isinstance(u, mi.ListType)]
    if not (text and lists):
        return None
    item = _unwrap(lists[0].item_type).type
    if _is_number(item):
        return "joints"
    if isinstance(item, mi.UnionType) and any(isinstance(u, mi.ListType) for u in item.types):
        return "pose"
    return None


TARGET_HELP = {
    "pose": "a variable (P1, P1*P3, P_CURR), 6 numbers (x y z a b c) or 16 (a 4x4 row by row)",
    "joints": "a variable (J1, J_CURR) or the joint angles in degrees",
}


def _words(t: Any, name: str) -> tuple[Any, Callable[[Any], Any], str] | None:
    """(nargs, conversion of the list of words, what the words are) for a field taking several."""
    target = _target_kind(t)
    if target is not None:
        return "+", lambda words: parse_target(words, pose=target == "pose"), TARGET_HELP[target]
    if isinstance(t, mi.ListType):
        item = _unwrap(t.item_type)
        fixed = t.min_length if t.min_length is not None and t.min_length == t.max_length else None
        if _target_kind(item.type) is not None:
            kind = _target_kind(item.type)
            return (fixed or "+", lambda words: [parse_target([w], pose=kind == "pose") for w in words],
                    f"each {TARGET_HELP[str(kind)]}, in quotes or with commas when it is numbers")
        if _is_number(item.type):
            return "+", lambda words: number_list(words, fixed, name), f"{fixed or 'the'} numbers"
        if isinstance(item.type, mi.ListType) and _is_number(item.type.item_type):
            cells = _unwrap(item.type.item_type)
            columns = item.type.min_length if item.type.min_length == item.type.max_length else None
            shape = (fixed, columns) if fixed and columns else None
            layout = f"{shape[0]}x{shape[1]} " if shape else ""
            return ("+", lambda words: matrix(words, shape, name, cells.nullable),
                    f"a {layout}matrix: its numbers row by row, or a JSON/TOML file holding {name!r} "
                    "(- for standard input)"
                    + ("; nan leaves a value out" if cells.nullable else ""))
    if isinstance(t, mi.DictType):
        key, value = _unwrap(t.key_type).type, _unwrap(t.value_type).type
        key_parse, value_parse = _scalar(key, frozenset()), _scalar(value, frozenset())
        if key_parse and value_parse:
            return "+", lambda words: pairs(words, key_parse[0], value_parse[0]), "KEY=VALUE words"
    return None
