"""Python client of the robot-can controller node (firmware::node): scan, status, parameters
by name, TOML configuration load/dump, mode, set-point, flash save/erase, CSV log, over any
python-can bus, with the repo's DBC as the contract (see python/README.md)."""
from .node import MODES, Node, NodeError, Status, open_bus, scan
from .protocol import Contract, Param, ProtocolError, load

__all__ = [
    "MODES",
    "Contract",
    "Node",
    "NodeError",
    "Param",
    "ProtocolError",
    "Status",
    "load",
    "open_bus",
    "scan",
]
