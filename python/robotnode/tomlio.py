"""Flat TOML parameter files, the simulator's format (examples/*.toml): one `name = value` per
parameter, SI units, choices by name. Read with the standard library's tomllib; written by
`dumps` (flat keys only: no tables, which these files never have)."""
from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def load(path: str | Path) -> dict:
    """The key/value pairs of a parameter file (tables are refused: the files are flat)."""
    try:
        return load_text(Path(path).read_text())
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


def load_text(text: str) -> dict:
    """As `load`, from TOML text."""
    data = tomllib.loads(text)
    nested = [k for k, v in data.items() if isinstance(v, dict)]
    if nested:
        raise ValueError(f"tables {', '.join(nested)} in a flat parameter file")
    return data


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        s = repr(v)
        # TOML needs a fraction or an exponent in a float
        return s if any(c in s for c in ".eE") else s + ".0"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"no TOML form for {v!r}")


def dumps(values: dict, header: str = "") -> str:
    """The TOML text of flat `values` (in their order), after `header` as comment lines."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    for k, v in values.items():
        key = k if _BARE_KEY.match(k) else _value(str(k))
        lines.append(f"{key} = {_value(v)}")
    return "\n".join(lines) + "\n"
