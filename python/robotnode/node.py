"""`Node`: one controller node on a CAN bus (python-can), spoken to through the robot's DBC
(cantools). Every call sends its frame and waits for the node's answer: a ParamAck for
parameters and the store, the next heartbeat for status and mode changes; a refusal raises
`NodeError` with the node's reason (the ParamAck's result name or the state seen)."""
from __future__ import annotations

import csv
import time
from dataclasses import dataclass
from pathlib import Path

import can

from . import protocol, tomlio
from .protocol import ACK_ID_BASE, CMD_BITS, Contract

#: CLI names of the mode requests -> the DBC's ModeCommand.request choices, and the state
#: each leads to.
MODES = {
    "config": ("Config", "Config"),
    "run": ("Run", "Run"),
    "stop": ("Stop", "Stopped"),
    "clear-fault": ("ClearFault", "Stopped"),
}


class NodeError(Exception):
    """The node refused a request or did not answer."""


@dataclass(frozen=True)
class Status:
    """One heartbeat: the node's id, state, latched fault, protocol version, counters."""

    node_id: int
    state: str
    fault: str
    version: int
    errors: dict
    seq: int


def _name(v) -> str:
    """A decoded choice (cantools NamedSignalValue) as its name."""
    return str(getattr(v, "name", v))


def _num(v) -> float:
    """A decoded signal as its number (a NamedSignalValue's code: a parameter id the DBC names)."""
    return getattr(v, "value", v)


def open_bus(channel: str = "vcan0", interface: str = "socketcan") -> can.BusABC:
    """A CAN FD bus (the protocol's frames are CAN FD with bit-rate switch)."""
    return can.Bus(channel=channel, interface=interface, fd=True)


def _status(node_id: int, d: dict) -> Status:
    """A decoded heartbeat as a Status."""
    return Status(
        node_id=node_id,
        state=_name(d["state"]),
        fault=_name(d["fault"]),
        version=int(_num(d["version"])),
        errors={k[4:]: int(_num(d[k])) for k in d if k.startswith("err_")},
        seq=int(_num(d["seq"])),
    )


def _heartbeat(contract: Contract, msg: can.Message) -> Status | None:
    if msg.is_extended_id or msg.is_remote_frame:
        return None
    hb = contract.message("Heartbeat")
    if msg.arbitration_id & ((1 << CMD_BITS) - 1) != hb.frame_id & ((1 << CMD_BITS) - 1):
        return None
    if len(msg.data) != hb.length:
        return None
    return _status(msg.arbitration_id >> CMD_BITS, hb.decode(bytes(msg.data), decode_choices=True))


def scan(bus: can.BusABC, contract: Contract, duration: float = 0.5) -> list[Status]:
    """The nodes heard on `bus` within `duration` s (their latest heartbeat each), by id."""
    seen: dict[int, Status] = {}
    end = time.monotonic() + duration
    while (left := end - time.monotonic()) > 0:
        msg = bus.recv(timeout=left)
        if msg is not None and (s := _heartbeat(contract, msg)) is not None:
            seen[s.node_id] = s
    return [seen[k] for k in sorted(seen)]


class Node:
    """The controller node `node_id` of `robot` on `bus` (see the module docs).

    >>> with Node.open("vcan0") as n:        # doctest: +SKIP
    ...     n.mode("config"); n.param_set("k_u", 25.0); n.param_get("k_u")
    """

    def __init__(
        self,
        bus: can.BusABC,
        robot: str = "rp",
        node_id: int = 1,
        dbc: str | Path | None = None,
        timeout: float = 1.0,
        own_bus: bool = False,
    ):
        self.bus = bus
        self.contract = protocol.load(robot, dbc)
        self.node_id = node_id
        self.timeout = timeout
        self._own_bus = own_bus

    @classmethod
    def open(cls, channel: str = "vcan0", interface: str = "socketcan", **kw) -> "Node":
        """A node on a bus of its own (closed with the node)."""
        return cls(open_bus(channel, interface), own_bus=True, **kw)

    def close(self):
        if self._own_bus:
            self.bus.shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- frames -------------------------------------------------------------------------

    def _frame_id(self, message) -> int:
        return self.node_id << CMD_BITS | (message.frame_id & ((1 << CMD_BITS) - 1))

    def send(self, name: str, **signals):
        """Sends message `name` of the DBC to this node (the version signal filled in)."""
        m = self.contract.message(name)
        if "version" in m.signal_tree and "version" not in signals:
            signals["version"] = self.contract.protocol_version
        data = m.encode(signals)
        self.bus.send(
            can.Message(
                arbitration_id=self._frame_id(m),
                data=data,
                is_extended_id=False,
                is_fd=True,
                bitrate_switch=True,
            )
        )

    def _from_node(self, msg: can.Message | None):
        """(message, decoded signals) of a frame this node sent, else None."""
        if msg is None or msg.is_extended_id or msg.is_remote_frame:
            return None
        if msg.arbitration_id >> CMD_BITS != self.node_id:
            return None
        m = self.contract.controller_message(msg.arbitration_id & ((1 << CMD_BITS) - 1))
        if m is None or len(msg.data) != m.length:
            return None
        return m, m.decode(bytes(msg.data), decode_choices=True)

    def _wait(self, accept, timeout: float | None = None, since: float | None = None):
        """The first decoded frame of this node that `accept(message, signals)` takes, received
        (kernel time stamp, `time.time()` scale) at or after `since` if given."""
        end = time.monotonic() + (self.timeout if timeout is None else timeout)
        while (left := end - time.monotonic()) > 0:
            msg = self.bus.recv(timeout=left)
            got = self._from_node(msg)
            if got is not None and got[0].name == "Heartbeat" and "arm_token" in got[1]:
                # the host heartbeat (docs/safety.md: arming, the command timeout): every node
                # heartbeat a listening client sees is answered with its arm token, so Run can
                # be armed and a node in Run keeps running while a client listens
                self.send("HostHeartbeat", arm_token=int(_num(got[1]["arm_token"])))
            if got is not None and (since is None or msg.timestamp >= since) and accept(*got):
                return got
        return None

    def _ack(self, param_id: int, what: str) -> float:
        got = self._wait(lambda m, d: m.name == "ParamAck" and int(_num(d["param_id"])) == param_id)
        if got is None:
            raise NodeError(f"{what}: no ParamAck from node {self.node_id} within {self.timeout} s")
        result = _name(got[1]["result"])
        if result != "Ok":
            raise NodeError(f"{what}: refused: {result}")
        return float(_num(got[1]["value"]))

    # --- verbs --------------------------------------------------------------------------

    def status(self, timeout: float | None = None, since: float | None = None) -> Status:
        """The node's next heartbeat (received at or after `since`, `time.time()` scale)."""
        got = self._wait(lambda m, d: m.name == "Heartbeat", timeout, since)
        if got is None:
            raise NodeError(f"no heartbeat from node {self.node_id}")
        return _status(self.node_id, got[1])

    def param(self, name: str) -> protocol.Param:
        try:
            return self.contract.params[name]
        except KeyError:
            raise NodeError(f"no parameter {name!r} on a {self.contract.robot} node") from None

    def param_get(self, name: str):
        """The value of parameter `name` (a choice by name, an integer as int)."""
        p = self.param(name)
        self.bus_flush()
        self.send("ParamGet", param_id=p.id)
        return p.from_wire(self._ack(p.id, f"param get {name}"))

    def param_set(self, name: str, value):
        """Sets parameter `name` (Config only) and returns the value the node took."""
        p = self.param(name)
        wire = p.to_wire(value)
        self.bus_flush()
        self.send("ParamSet", param_id=p.id, value=wire)
        return p.from_wire(self._ack(p.id, f"param set {name} = {value}"))

    def config_load(self, source, skip_unknown: bool = False) -> dict:
        """Sets every parameter of a TOML file (path) or dict, in its order; returns what the
        node took. Keys that are no parameter of this node are refused before anything is
        sent (`skip_unknown`: left out, e.g. the host plant's keys of examples/rrp.toml)."""
        values = tomlio.load(source) if isinstance(source, (str, Path)) else dict(source)
        unknown = [k for k in values if k not in self.contract.params]
        if unknown and not skip_unknown:
            raise NodeError(f"config load: no parameter {', '.join(unknown)} on this node")
        return {k: self.param_set(k, v) for k, v in values.items() if k not in unknown}

    def config_dump(self, everything: bool = False) -> dict:
        """The node's parameters as a TOML file holds them: the robot's parameter-file keys
        (the simulator's --params file), or every parameter (`everything`)."""
        keys = self.contract.params if everything else self.contract.file_keys
        return {k: self.param_get(k) for k in keys}

    def mode(self, request: str, check: bool = True) -> Status:
        """Requests a state change (config, run, stop, clear-fault) and returns the second
        heartbeat after it; with `check`, a state other than the one requested raises NodeError."""
        try:
            choice, state = MODES[request]
        except KeyError:
            raise NodeError(f"mode {request!r}: one of {', '.join(MODES)}") from None
        if request == "run":
            # a heartbeat first: its arm token, echoed by _wait, arms the node for Run
            self.status(timeout=self.timeout + 0.5)
        sent = time.time()
        self.send("ModeCommand", request=choice)
        # the first heartbeat after the send may have left the node before it took the
        # command; the second one (a heartbeat period later) reflects it
        first = self._wait(lambda m, d: m.name == "Heartbeat", self.timeout + 0.5, sent)
        if first is None:
            raise NodeError(f"mode {request}: no heartbeat from node {self.node_id}")
        s = self.status(timeout=self.timeout + 0.5)
        if check and s.state != state:
            raise NodeError(f"mode {request}: the node is in {s.state} (fault {s.fault})")
        return s

    def setpoint(self, **signals):
        """Sends the robot's set-point (the DBC's Setpoint signals, e.g. u_d=0.1, lambda_d=5)."""
        self.send("Setpoint", **signals)

    def save(self) -> int:
        """Stores the configuration in the node's flash (Config only); the number of values."""
        return int(self._store("ConfigSave", "config save"))

    def erase(self):
        """Erases the stored configuration: the defaults at the next boot (Config only)."""
        self._store("ConfigErase", "config erase")

    def _store(self, name: str, what: str) -> float:
        m = self.contract.message(name)
        self.bus_flush()
        self.send(name)
        return self._ack(ACK_ID_BASE | (m.frame_id & ((1 << CMD_BITS) - 1)), what)

    def log(self, out: str | Path, duration: float) -> int:
        """Writes every frame of the bus the DBC knows, for `duration` s, to CSV (one row per
        signal: time, frame id, message, signal, value, unit); returns the frames written."""
        db = self.contract.db
        n = 0
        with open(out, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t_s", "frame_id", "message", "signal", "value", "unit"])
            t0 = None
            end = time.monotonic() + duration
            while (left := end - time.monotonic()) > 0:
                msg = self.bus.recv(timeout=left)
                if msg is None or msg.is_extended_id or msg.is_remote_frame:
                    continue
                try:
                    m = db.get_message_by_frame_id(msg.arbitration_id)
                except KeyError:
                    got = self._from_node(msg)
                    if got is None:
                        continue
                    m = got[0]
                if len(msg.data) != m.length:
                    continue
                d = m.decode(bytes(msg.data), decode_choices=False)
                t0 = msg.timestamp if t0 is None else t0
                for sig in m.signals:
                    w.writerow(
                        [
                            f"{msg.timestamp - t0:.6f}",
                            f"0x{msg.arbitration_id:03x}",
                            m.name,
                            sig.name,
                            d[sig.name],
                            sig.unit or "",
                        ]
                    )
                n += 1
        return n

    def bus_flush(self):
        """Drops the frames received so far (so an answer is matched to its request)."""
        while self.bus.recv(timeout=0) is not None:
            pass
