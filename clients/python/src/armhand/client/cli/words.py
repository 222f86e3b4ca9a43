"""Command-line words into the values of command fields: targets, numbers, matrices (or the
file holding one; `-` reads it from standard input), KEY=VALUE maps and JSON. Each failure is
a BadArguments saying what would have been accepted."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from armhand.runtime.file_arguments import is_stdin, load_document, name_of


class BadArguments(ValueError):
    """Words the command line cannot turn into the command's fields."""


def on_off(text: str) -> bool:
    words = {"on": True, "off": False, "1": True, "0": False, "true": True, "false": False}
    if text.lower() not in words:
        raise argparse.ArgumentTypeError(f"expected on or off, got {text!r}")
    return words[text.lower()]


def parse_target(tokens: list[str], *, pose: bool) -> str | list[Any]:
    """A variable name, or numbers as separate words or one word with commas or spaces."""
    if len(tokens) == 1:
        words = tokens[0].replace(",", " ").split()
        if len(words) == 1:
            try:
                float(words[0])
            except ValueError:
                return words[0].upper()  # MELFA names are case-insensitive; the wire takes upper case
            raise BadArguments(f"one number is not a target: give 6 numbers or a variable name, got {tokens[0]!r}")
        tokens = words
    values = floats(tokens)
    if not pose:
        return values
    if len(values) == 6:
        return values
    if len(values) == 16:
        return [values[i:i + 4] for i in range(0, 16, 4)]
    raise BadArguments(f"a pose is 6 numbers (x y z a b c) or 16 (a 4x4 row by row), got {len(values)}")


def floats(words: list[str]) -> list[float]:
    try:
        return [float(w) for w in words]
    except ValueError:
        raise BadArguments(f"expected numbers, got {' '.join(words)!r}") from None


def number_list(words: list[str], fixed: int | None, name: str) -> list[float]:
    values = floats(" ".join(words).replace(",", " ").split())
    if fixed is not None and len(values) != fixed:
        raise BadArguments(f"{name}: expected {fixed} numbers, got {len(values)}")
    return values


def matrix(words: list[str], shape: tuple[int, int] | None, name: str, nullable: bool) -> list[list[Any]]:
    if len(words) == 1 and (is_stdin(words[0]) or Path(words[0]).is_file()):
        rows = _document(words[0]).get(name)
        if not isinstance(rows, list):
            raise BadArguments(f"{name_of(words[0])}: no {name!r} matrix in the file")
    elif len(words) == 1 and not _is_numeric_word(words[0]):
        raise BadArguments(f"{name}: {words[0]}: no such file")
    else:
        if shape is None:
            raise BadArguments(f"{name}: give a JSON/TOML file holding {name!r}")
        flat = floats(words)
        if len(flat) != shape[0] * shape[1]:
            raise BadArguments(f"{name}: expected {shape[0] * shape[1]} numbers (a {shape[0]}x{shape[1]} matrix, "
                               f"row by row) or a file, got {len(flat)}")
        rows = [flat[i:i + shape[1]] for i in range(0, len(flat), shape[1])]
    if nullable:  # NaN and nil both say "no value" on the wire; nil is the plain one
        rows = [[None if isinstance(v, float) and math.isnan(v) else v for v in row] if isinstance(row, list) else row
                for row in rows]
    return rows


def _is_numeric_word(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def _document(path: str) -> dict[str, Any]:
    try:
        document = load_document(path)
    except OSError as error:
        raise BadArguments(f"{name_of(path)}: {error}") from None
    except ValueError as error:  # it names the file
        raise BadArguments(str(error)) from None
    if not isinstance(document, dict):
        raise BadArguments(f"{name_of(path)}: expected a table (TOML) or an object (JSON)")
    return document


def pairs(words: list[str], key: Callable[[str], Any], value: Callable[[str], Any]) -> dict[Any, Any]:
    out = {}
    for word in words:
        k, sep, v = word.partition("=")
        try:
            if not sep:
                raise ValueError
            out[key(k)] = value(v)
        except (ValueError, argparse.ArgumentTypeError) as error:
            detail = f" ({error})" if str(error) else ""
            raise BadArguments(f"{word!r}: expected KEY=VALUE{detail}") from None
    return out


def json_word(text: str) -> Any:
    try:
        return json.loads(text)
    except ValueError as error:
        raise BadArguments(f"{text!r} is not JSON: {error}") from None
