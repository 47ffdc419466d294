"""The Python client against the firmware node over real SocketCAN: `host-sim controller` (the
firmware's ControllerNode through hal-socketcan) on vcan0, driven through robotnode's API and
its CLI. Runs through scripts/vcan-run (scripts/test.d/75-python-vcan); without python-can or
a vcan0 it fails (ImportError, or the bus cannot open), it never skips.

ROBOTNODE_HOST_SIM: the host-sim binary (release build); ROBOTNODE_CAN: the interface."""
import csv
import os
import contextlib
import io
import subprocess
import sys
import tempfile
import threading
import time
import unittest
from pathlib import Path

import can  # noqa: F401  (python-can missing: this test fails here, loudly)

import robotnode
from robotnode import tomlio

REPO = Path(__file__).resolve().parents[2]
IFACE = os.environ.get("ROBOTNODE_CAN", "vcan0")
HOST_SIM = os.environ.get("ROBOTNODE_HOST_SIM", str(REPO / "target" / "release" / "host-sim"))


def cli(*args):
    """The CLI as a user runs it: (exit status, stdout, stderr)."""
    env = dict(os.environ, PYTHONPATH=str(REPO / "python"))
    p = subprocess.run(
        [sys.executable, "-m", "robotnode", "--channel", IFACE, "--timeout", "3", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    return p.returncode, p.stdout, p.stderr


def cli_here(*args):
    """robotnode's CLI main() in this process: (exit status, stdout, stderr)."""
    from robotnode import cli as robotnode_cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = robotnode_cli.main(["--channel", IFACE, "--timeout", "3", *args])
    return rc, out.getvalue(), err.getvalue()


class FirmwareNodeOverVcan(unittest.TestCase):
    """One session, in order (the test names sort in it): the node starts in Init."""

    @classmethod
    def setUpClass(cls):
        if not Path(HOST_SIM).is_file():
            raise RuntimeError(f"no host-sim binary at {HOST_SIM} (cargo build --release -p host-sim)")
        cls.bus = robotnode.open_bus(IFACE)
        cls.proc = subprocess.Popen(
            [HOST_SIM, "controller", "--can", IFACE, "--duration", "300"],
            stdout=subprocess.DEVNULL,
        )
        cls.node = robotnode.Node(cls.bus, timeout=3.0)
        cls.node.status(timeout=10.0)

    @classmethod
    def tearDownClass(cls):
        cls.proc.terminate()
        try:
            cls.proc.wait(timeout=10)
        finally:
            cls.bus.shutdown()

    def test_1_scan_finds_the_node_in_init(self):
        nodes = robotnode.scan(self.bus, self.node.contract, duration=0.5)
        self.assertEqual([(s.node_id, s.state, s.fault, s.version) for s in nodes], [(1, "Init", "None", 2)])

    def test_2_parameters_by_name(self):
        n = self.node
        with self.assertRaisesRegex(robotnode.NodeError, "WrongState"):
            n.param_set("k_u", 25.0)
        self.assertEqual(n.mode("config").state, "Config")
        self.assertEqual(n.param_set("k_u", 25.0), 25.0)
        self.assertEqual(n.param_get("k_u"), 25.0)
        self.assertEqual(n.param_set("law", "feedforward"), "feedforward")
        self.assertEqual(n.param_get("law"), "feedforward")
        self.assertEqual(n.param_set("watchdog_periods", 7), 7)
        with self.assertRaisesRegex(robotnode.NodeError, "OutOfRange"):
            n.param_set("k_u", -1.0)
        self.assertEqual(n.param_get("k_u"), 25.0, "a refused write changed the value")
        with self.assertRaisesRegex(robotnode.NodeError, "no parameter"):
            n.param_get("I_off")

    def test_3_config_load_and_dump_round_trip(self):
        n = self.node
        example = REPO / "examples" / "rp.toml"
        # the example with every value changed (so the dump cannot be the defaults)
        values = {k: round(v * 1.5, 6) for k, v in tomlio.load(example).items()}
        with tempfile.TemporaryDirectory() as d:
            f = Path(d) / "in.toml"
            f.write_text(tomlio.dumps(values))
            taken = n.config_load(f)
            self.assertEqual(taken, values)
            self.assertEqual(n.config_dump(), values)
            # every parameter: the file written by dump --all loads back to the same dump
            everything = n.config_dump(everything=True)
            self.assertEqual(everything["k_u"], 25.0)
            self.assertEqual(everything["law"], "feedforward")
            g = Path(d) / "all.toml"
            g.write_text(tomlio.dumps(everything))
            n.config_load(g)
            self.assertEqual(tomlio.load(g), n.config_dump(everything=True))
        with self.assertRaisesRegex(robotnode.NodeError, "I_off"):
            n.config_load(REPO / "examples" / "rrp.toml")

    def test_4_the_host_sim_node_has_no_store(self):
        # host-sim controller runs the node without a flash: save and erase say so
        with self.assertRaisesRegex(robotnode.NodeError, "NoStore"):
            self.node.save()
        with self.assertRaisesRegex(robotnode.NodeError, "NoStore"):
            self.node.erase()

    def test_5_mode_setpoint_and_the_watchdog(self):
        n = self.node
        # Run needs a set-point: refused, the node stays in Config
        with self.assertRaisesRegex(robotnode.NodeError, "Config"):
            n.mode("run")
        n.setpoint(u_d=0.1, lambda_d=5.0)
        s = n.mode("run", check=False)
        # no joint states on this bus: the watchdog (7 periods) latches its fault
        deadline = time.monotonic() + 5
        while s.state != "Fault" and time.monotonic() < deadline:
            s = n.status()
        self.assertEqual((s.state, s.fault), ("Fault", "Watchdog"))
        self.assertEqual(n.mode("clear-fault").state, "Stopped")
        self.assertEqual(n.mode("config").state, "Config")

    def test_6_log_writes_the_traffic_with_units(self):
        other = robotnode.open_bus(IFACE)
        sender = robotnode.Node(other)
        t = threading.Timer(0.2, lambda: sender.setpoint(u_d=0.25, lambda_d=-3.0))
        t.start()
        try:
            with tempfile.TemporaryDirectory() as d:
                out = Path(d) / "bus.csv"
                frames = self.node.log(out, duration=1.0)
                with out.open() as f:
                    rows = list(csv.DictReader(f))
        finally:
            t.join()
            other.shutdown()
        self.assertGreaterEqual(frames, 5)
        states = [r["value"] for r in rows if (r["message"], r["signal"]) == ("Heartbeat", "state")]
        self.assertTrue(states and all(v == "1" for v in states), states)
        sp = {r["signal"]: r for r in rows if r["message"] == "Setpoint"}
        self.assertEqual((float(sp["u_d"]["value"]), sp["u_d"]["unit"]), (0.25, "m/s"))
        self.assertEqual((float(sp["lambda_d"]["value"]), sp["lambda_d"]["unit"]), (-3.0, "N"))

    def test_7_the_cli(self):
        # the entry point as a user runs it, once (a Python start costs ~30 s under the VM's
        # emulated CPU); the other verbs through the same main() in this process
        rc, out, err = cli("scan")
        self.assertEqual(rc, 0, err)
        self.assertIn("node 1: state Config, fault None, protocol 2", out)
        rc, out, err = cli_here("param", "set", "k_lambda", "12.5")
        self.assertEqual((rc, out.strip()), (0, "k_lambda = 12.5"), err)
        self.assertEqual(self.node.param_get("k_lambda"), 12.5)
        rc, out, err = cli_here("config", "dump")
        self.assertEqual(rc, 0, err)
        self.assertEqual(set(tomlio.load_text(out)), {"I1", "I2", "m2", "d", "L"})
        rc, out, err = cli_here("config", "save")
        self.assertEqual(rc, 1)
        self.assertIn("NoStore", err)
        rc, out, err = cli_here("mode", "stop")
        self.assertEqual(rc, 0, err)
        self.assertIn("state Stopped", out)


if __name__ == "__main__":
    unittest.main()
