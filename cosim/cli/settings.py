"""Settings on the command line: ``--set NAME=VALUE`` of ``run`` and ``export-ssp``,
``--set``, ``--grid`` and ``--zip`` of ``sweep``.

One parser types every value: ``true``/``false`` (any case) are booleans, an optional sign
and digits an integer, anything ``float()`` reads a float, anything else a string.
"""

from __future__ import annotations

import re

from cosim.errors import ConfigurationError

_INTEGER = re.compile(r"^[+-]?\d+$")


def parse_value(text: str):
    """``"0.04"`` -> 0.04, ``"3"`` -> 3, ``"true"`` -> True, anything else the string."""
    text = text.strip()
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    if _INTEGER.match(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def split_assignment(option: str, item: str, problems: list[str]) -> tuple[str, str] | None:
    """``NAME=TEXT`` -> ``(NAME, TEXT)``; a malformed item is added to ``problems``."""
    name, sep, text = item.partition("=")
    name = name.strip()
    if not sep or not name or not text.strip():
        problems.append(f"{option} expects NAME=VALUE, got {item!r}.")
        return None
    return name, text


def parse_settings(items: list[str], option: str = "--set") -> dict:
    """``["Gamma=80", "law=emod", "delay_compensation=false"]`` -> typed values; every
    malformed item is reported at once."""
    problems: list[str] = []
    values = {}
    for item in items:
        pair = split_assignment(option, item, problems)
        if pair is not None:
            values[pair[0]] = parse_value(pair[1])
    if problems:
        raise ConfigurationError(" ".join(problems))
    return values


def parse_sweep_values(option: str, text: str):
    """The values of ``--grid`` or ``--zip``: ``V1,V2,...``, or for ``--grid`` an inclusive
    range ``START:STOP[:STEP]`` of numbers (a range table of the sweep format)."""
    parts = [parse_value(p) for p in text.split(":")]
    numbers = all(isinstance(p, (int, float)) and not isinstance(p, bool) for p in parts)
    if option == "--grid" and len(parts) in (2, 3) and numbers:
        table = {"start": parts[0], "stop": parts[1]}
        if len(parts) == 3:
            table["step"] = parts[2]
        return table
    return [parse_value(p) for p in text.split(",")]
