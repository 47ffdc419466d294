"""`robotnode` (or `python3 -m robotnode`): the Node's verbs from the command line.

    robotnode --channel vcan0 scan
    robotnode status
    robotnode param get k_u
    robotnode param set k_u 25
    robotnode config load examples/rp.toml
    robotnode config dump [--all] [--out FILE]
    robotnode config save | config erase
    robotnode mode config|run|stop|clear-fault
    robotnode setpoint u_d=0.1 lambda_d=5
    robotnode log --out bus.csv --duration 2

Exit status 0 on success, 1 when the node refused or did not answer (the reason on stderr).
"""
from __future__ import annotations

import argparse
import sys

from . import tomlio
from .node import MODES, Node, NodeError, open_bus, scan
from .protocol import ProtocolError, load


def _status_line(s) -> str:
    errors = " ".join(f"{k}={v}" for k, v in s.errors.items())
    return f"node {s.node_id}: state {s.state}, fault {s.fault}, protocol {s.version}, refused {errors}"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="robotnode", description=__doc__.splitlines()[0])
    p.add_argument("--channel", default="vcan0", help="CAN interface (default vcan0)")
    p.add_argument("--interface", default="socketcan", help="python-can interface")
    p.add_argument("--robot", default="rp", help="rp, rrp or link (picks the DBC)")
    p.add_argument("--node-id", type=int, default=1)
    p.add_argument("--dbc", help="a DBC file instead of the installed one")
    p.add_argument("--timeout", type=float, default=1.0, help="answer timeout, s")
    sub = p.add_subparsers(dest="verb", required=True)
    s = sub.add_parser("scan", help="nodes from their heartbeats")
    s.add_argument("--duration", type=float, default=0.5)
    sub.add_parser("status", help="the node's next heartbeat")
    s = sub.add_parser("param", help="get or set a parameter by name")
    ps = s.add_subparsers(dest="op", required=True)
    g = ps.add_parser("get")
    g.add_argument("name")
    st = ps.add_parser("set")
    st.add_argument("name")
    st.add_argument("value")
    s = sub.add_parser("config", help="TOML load/dump, flash save/erase")
    cs = s.add_subparsers(dest="op", required=True)
    ld = cs.add_parser("load")
    ld.add_argument("file")
    ld.add_argument("--skip-unknown", action="store_true", help="leave out keys the node lacks")
    dp = cs.add_parser("dump")
    dp.add_argument("--all", action="store_true", help="every parameter, not only the file's")
    dp.add_argument("--out", help="write here instead of stdout")
    cs.add_parser("save")
    cs.add_parser("erase")
    s = sub.add_parser("mode", help="state change")
    s.add_argument("request", choices=list(MODES))
    s = sub.add_parser("setpoint", help="NAME=VALUE for each Setpoint signal")
    s.add_argument("signals", nargs="+")
    s = sub.add_parser("log", help="bus traffic to CSV")
    s.add_argument("--out", required=True)
    s.add_argument("--duration", type=float, default=1.0)
    return p


def run(a) -> int:
    contract = load(a.robot, a.dbc)
    bus = open_bus(a.channel, a.interface)
    try:
        if a.verb == "scan":
            nodes = scan(bus, contract, a.duration)
            for s in nodes:
                print(_status_line(s))
            if not nodes:
                raise NodeError(f"no node heard on {a.channel} within {a.duration} s")
            return 0
        n = Node(bus, robot=a.robot, node_id=a.node_id, dbc=a.dbc, timeout=a.timeout)
        if a.verb == "status":
            print(_status_line(n.status()))
        elif a.verb == "param" and a.op == "get":
            print(f"{a.name} = {n.param_get(a.name)}")
        elif a.verb == "param":
            print(f"{a.name} = {n.param_set(a.name, a.value)}")
        elif a.verb == "config" and a.op == "load":
            for k, v in n.config_load(a.file, skip_unknown=a.skip_unknown).items():
                print(f"{k} = {v}")
        elif a.verb == "config" and a.op == "dump":
            text = tomlio.dumps(
                n.config_dump(everything=a.all),
                header=f"robotnode config dump of node {a.node_id} ({a.robot}), SI units",
            )
            if a.out:
                with open(a.out, "w") as f:
                    f.write(text)
            else:
                sys.stdout.write(text)
        elif a.verb == "config" and a.op == "save":
            print(f"config save: {n.save()} values stored")
        elif a.verb == "config" and a.op == "erase":
            n.erase()
            print("config erase: done (defaults at the next boot)")
        elif a.verb == "mode":
            print(_status_line(n.mode(a.request)))
        elif a.verb == "setpoint":
            sig = {}
            for item in a.signals:
                k, _, v = item.partition("=")
                if not _:
                    raise NodeError(f"setpoint: {item!r} is not NAME=VALUE")
                sig[k] = float(v)
            n.setpoint(**sig)
        elif a.verb == "log":
            print(f"log: {n.log(a.out, a.duration)} frames to {a.out}")
        return 0
    finally:
        bus.shutdown()


def main(argv=None) -> int:
    a = parser().parse_args(argv)
    try:
        return run(a)
    except (NodeError, ProtocolError, ValueError) as e:
        print(f"robotnode: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
