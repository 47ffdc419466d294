"""The node's contract as files: the DBC of the robot's bus (frames, signals, units, value
tables: parameter ids, states, faults, results) read with cantools, and description.json
(generated from the firmware's configuration descriptions by tests/tests/python_description.rs)
for what a DBC cannot say: each parameter's kind (real, integer, choice names), section and
which sections a robot's TOML parameter file holds.

Parameter names and ids come from the DBC's value table of ParamSet.param_id; a description
that disagrees with it is refused (ProtocolError), so the two files cannot drift apart
silently.
"""
from __future__ import annotations

import json
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path

import cantools

PACKAGE = Path(__file__).resolve().parent

#: The DBC file of each robot's bus (as in docs/: `host-sim gen dbc --robot NAME`).
DBC_FILES = {"rp": "robot.dbc", "rrp": "robot-rrp.dbc", "link": "robot-link.dbc"}

#: Low 5 bits of a frame id: the command; the rest: the node id (`node_id << 5 | cmd`).
CMD_BITS = 5

#: `ParamAck.param_id` of the answers to ConfigSave / ConfigErase: 0xFF00 | command.
ACK_ID_BASE = 0xFF00


class ProtocolError(Exception):
    """The DBC or the description cannot be used (missing, inconsistent)."""


def dbc_path(robot: str, dbc: str | Path | None = None) -> Path:
    """The DBC of `robot`: `dbc` if given, else the copy installed with the package, else the
    repository's docs/ (running from the source tree)."""
    if dbc is not None:
        return Path(dbc)
    try:
        name = DBC_FILES[robot]
    except KeyError:
        raise ProtocolError(f"unknown robot {robot!r} (one of {', '.join(DBC_FILES)})") from None
    for candidate in (PACKAGE / "dbc" / name, PACKAGE.parent.parent / "docs" / name):
        if candidate.is_file():
            return candidate
    raise ProtocolError(f"no {name}: not installed with the package and no repository docs/")


@dataclass(frozen=True)
class Param:
    """One configuration row: the DBC's name and id, the description's kind and range."""

    name: str
    id: int
    section: str
    unit: str
    kind: str  # "real" | "integer" | "choice"
    choices: tuple[str, ...]
    min: float
    min_open: bool
    max: float
    default: float

    def to_wire(self, value) -> float:
        """A TOML or command-line value as the f32 the wire carries: a choice by its name (or
        code), an integer whole, a real as is. Range checks are the node's (its ParamAck)."""
        if self.kind == "choice" and isinstance(value, str):
            if value not in self.choices:
                raise ValueError(f"{self.name}: {value!r} is none of {', '.join(self.choices)}")
            return float(self.choices.index(value))
        if isinstance(value, bool):
            raise ValueError(f"{self.name}: a boolean is no value of this parameter")
        if isinstance(value, str):
            value = float(value)
        return float(value)

    def from_wire(self, value: float):
        """The wire value as a TOML value: a choice's name, an int, or the shortest decimal
        that is the same f32."""
        if self.kind == "choice":
            code = int(value)
            if code == value and 0 <= code < len(self.choices):
                return self.choices[code]
            return value
        if self.kind == "integer" and value == int(value):
            return int(value)
        return f32_shortest(value)


def f32(x: float) -> float:
    """`x` rounded to single precision (what the wire and the firmware hold)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def f32_shortest(x: float) -> float:
    """The shortest decimal whose f32 is f32(x), as a float (0.1f32 -> 0.1)."""
    target = f32(x)
    for digits in range(1, 10):
        candidate = float(f"{target:.{digits}g}")
        if f32(candidate) == target:
            return candidate
    return target


@dataclass
class Contract:
    """A robot's DBC and description: messages by command, parameters by name and id."""

    robot: str
    db: cantools.database.can.Database
    params: dict[str, Param]
    file_keys: tuple[str, ...]
    protocol_version: int
    controller_id: int
    by_cmd: dict[int, object] = field(default_factory=dict)

    @property
    def param_by_id(self) -> dict[int, Param]:
        return {p.id: p for p in self.params.values()}

    def message(self, name: str):
        return self.db.get_message_by_name(name)

    def controller_message(self, cmd: int):
        """The controller-role message of command `cmd` (any node id), or None."""
        return self.by_cmd.get(cmd)


def load(robot: str = "rp", dbc: str | Path | None = None) -> Contract:
    """The contract of `robot` (its DBC, see `dbc_path`, and the packaged description)."""
    path = dbc_path(robot, dbc)
    db = cantools.database.load_file(str(path))
    # the protocol version: the DBC's bus comment "robot-can protocol N ..."
    comment = _bus_comment(path)
    m = re.search(r"robot-can protocol (\d+)", comment)
    if not m:
        raise ProtocolError(f"{path}: no 'robot-can protocol N' in the bus comment")
    version = int(m.group(1))
    heartbeat = db.get_message_by_name("Heartbeat")
    controller_id = heartbeat.frame_id >> CMD_BITS
    by_cmd = {
        msg.frame_id & ((1 << CMD_BITS) - 1): msg
        for msg in db.messages
        if msg.frame_id >> CMD_BITS == controller_id
    }
    table = db.get_message_by_name("ParamSet").get_signal_by_name("param_id").choices
    if not table:
        raise ProtocolError(f"{path}: ParamSet.param_id has no value table of parameter ids")
    dbc_ids = {str(name): int(code) for code, name in table.items()}
    desc = json.loads((PACKAGE / "description.json").read_text())
    rows = {}
    for s in desc["sections"]:
        for f in s["fields"]:
            rows.setdefault(f["name"], []).append((s["name"], f))
    robot_desc = next((r for r in desc["robots"] if r["name"] == robot), None)
    if robot_desc is None:
        raise ProtocolError(f"description.json has no robot {robot!r}")
    sections = [desc["node_section"], *robot_desc["sections"]]
    params = {}
    for name, pid in dbc_ids.items():
        match = [(s, f) for s, f in rows.get(name, []) if s in sections and f["id"] == pid]
        if len(match) != 1:
            raise ProtocolError(
                f"{path}: parameter {name} = {pid:#06x} is not one row of the description "
                f"(sections {', '.join(sections)}): regenerate description.json or the DBC"
            )
        s, f = match[0]
        params[name] = Param(
            name=name,
            id=pid,
            section=s,
            unit=f["unit"],
            kind=f["kind"],
            choices=tuple(f["choices"]),
            min=f["min"],
            min_open=f["min_open"],
            max=f["max"],
            default=f["default"],
        )
    missing = [
        f["name"]
        for s in desc["sections"]
        if s["name"] in sections
        for f in s["fields"]
        if f["name"] not in params
    ]
    if missing:
        raise ProtocolError(f"{path}: the DBC's value table lacks {', '.join(missing)}")
    file_keys = tuple(
        f["name"] for s in desc["sections"] if s["name"] in robot_desc["file"] for f in s["fields"]
    )
    return Contract(
        robot=robot,
        db=db,
        params=params,
        file_keys=file_keys,
        protocol_version=version,
        controller_id=controller_id,
        by_cmd=by_cmd,
    )


def _bus_comment(path: Path) -> str:
    """The DBC's network comment (`CM_ "...";`)."""
    for line in path.read_text().splitlines():
        if line.startswith('CM_ "'):
            return line
    return ""
