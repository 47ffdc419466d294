"""The client's contract without a bus: every robot's DBC and description.json load and agree
(names, ids) with docs/parameters.md, which the firmware's descriptions generate; TOML values
survive a dump/load; values map to and from the wire by kind."""
import math
import re
import tempfile
import unittest
from pathlib import Path

import robotnode
from robotnode import tomlio
from robotnode.protocol import f32, f32_shortest

REPO = Path(__file__).resolve().parents[2]


def documented_params():
    """(name, id, section) of every row of docs/parameters.md."""
    rows, section = [], None
    for line in (REPO / "docs" / "parameters.md").read_text().splitlines():
        m = re.match(r"^## .*\(`([a-z.]+)`\)$", line)
        if m:
            section = m.group(1)
        m = re.match(r"^\| `([^`]+)` \| (0x[0-9a-fA-F]{4}) \|", line)
        if m and section:
            rows.append((m.group(1), int(m.group(2), 16), section))
    return rows


class Contract(unittest.TestCase):
    def test_every_robot_has_the_documented_parameters(self):
        docs = documented_params()
        self.assertGreater(len(docs), 20)
        for robot, sections in {
            "rp": ("node", "select", "rp.control", "rp.model"),
            "rrp": ("node", "select", "rrp.control", "rrp.model", "rrp.pose"),
            "link": ("node", "select", "link.control", "link.model", "link.payload"),
        }.items():
            c = robotnode.load(robot)
            want = {(n, i, s) for n, i, s in docs if s in sections}
            got = {(p.name, p.id, p.section) for p in c.params.values()}
            self.assertEqual(got, want, robot)
            self.assertEqual(c.protocol_version, 2)
        self.assertEqual(robotnode.load("rp").file_keys, ("I1", "I2", "m2", "d", "L"))

    def test_values_map_by_kind(self):
        c = robotnode.load("rp")
        law, wd, k_u = c.params["law"], c.params["watchdog_periods"], c.params["k_u"]
        self.assertEqual(law.to_wire("feedforward"), 0.0)
        self.assertEqual(law.from_wire(1.0), "feedback")
        with self.assertRaises(ValueError):
            law.to_wire("sideways")
        self.assertEqual(wd.from_wire(7.0), 7)
        self.assertIsInstance(wd.from_wire(7.0), int)
        self.assertEqual(k_u.from_wire(f32(0.1)), 0.1)

    def test_shortest_f32_decimal(self):
        for x in [0.1, 0.2, 1e-5, 9.81, 0.16667, 1234.5678, -3.3e7]:
            s = f32_shortest(f32(x))
            self.assertEqual(f32(s), f32(x))
            self.assertLessEqual(len(repr(s)), len(repr(x)) + 1)


class Toml(unittest.TestCase):
    def test_the_example_files_survive_a_dump(self):
        for name in ["rp.toml", "rrp.toml", "link.toml"]:
            data = tomlio.load(REPO / "examples" / name)
            text = tomlio.dumps(data, header="test")
            with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
                f.write(text)
            again = tomlio.load(f.name)
            Path(f.name).unlink()
            self.assertEqual(again, data, name)
            self.assertTrue(all(not isinstance(v, float) or math.isfinite(v) for v in again.values()))

    def test_kinds_are_kept(self):
        text = tomlio.dumps({"a": 1, "b": 2.0, "c": "feedback", "d": 1e-05})
        self.assertEqual(tomlio.load_text(text), {"a": 1, "b": 2.0, "c": "feedback", "d": 1e-05})


if __name__ == "__main__":
    unittest.main()
