#!/usr/bin/env python3
"""Independent decoder for the cross-check in tests/tests/protocol_cantools.rs.

usage: cantools_decode.py DBC FRAMES

FRAMES holds JSON lines {"id": <id>, "data": "<hex>", "extended": <bool, default false>}.
Prints one JSON object:
{"messages": [<each DBC message's definition as cantools parsed it>],
 "decoded": [{"id", "name", "signals": {name: physical value},
              "labels": {name: value-table name}} for each frame, in order,
             or {"id", "refused": <why>} for a frame no DBC message describes]}.
A NaN or infinite value (a float signal) is the string "nan", "inf" or "-inf" (JSON has none).
"labels" holds the signals whose raw value has a name in the DBC's value table (VAL_).
A frame matches a DBC message only if its id *and* its id format (11 or 29 bits) are the
message's: cantools looks messages up by the id's number alone, so a 29-bit 0x110 would
otherwise decode as JointState_1, a frame the node refuses.
Exit status 3 if cantools is not installed (install it with scripts/setup).
"""
import json
import math
import sys

try:
    import cantools
except ImportError as e:  # the Rust test turns this into a failure naming scripts/setup
    print(f"cantools is not installed ({e}); run scripts/setup", file=sys.stderr)
    sys.exit(3)


def signal_def(s):
    return {
        "name": s.name,
        "start": s.start,
        "length": s.length,
        "byte_order": s.byte_order,
        "is_signed": s.is_signed,
        "is_float": s.is_float,
        "scale": s.scale,
        "offset": s.offset,
        "minimum": s.minimum,
        "maximum": s.maximum,
        "unit": s.unit,
        "choices": {str(int(k)): str(v) for k, v in (s.choices or {}).items()},
    }


def num(v):
    """A signal's value for JSON: the float, or for NaN and +-inf its name ("nan", "inf")."""
    x = float(v)
    return x if math.isfinite(x) else str(x)


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    db = cantools.database.load_file(sys.argv[1], database_format="dbc", strict=True)
    messages = [
        {
            "id": m.frame_id,
            "name": m.name,
            "length": m.length,
            "senders": list(m.senders),
            "cycle_time": m.cycle_time,
            "is_fd": m.is_fd,
            "is_extended_frame": m.is_extended_frame,
            "signals": [signal_def(s) for s in m.signals],
        }
        for m in db.messages
    ]
    decoded = []
    with open(sys.argv[2], encoding="utf-8") as f:
        for line in f:
            if not line.strip():
                continue
            frame = json.loads(line)
            data = bytes.fromhex(frame["data"])
            extended = bool(frame.get("extended", False))
            try:
                msg = db.get_message_by_frame_id(frame["id"])
            except KeyError:
                decoded.append({"id": frame["id"], "refused": "no message has this id"})
                continue
            if msg.is_extended_frame != extended:
                decoded.append({"id": frame["id"], "refused": "id format differs from the DBC"})
                continue
            values = msg.decode(data, decode_choices=False, scaling=True)
            named = msg.decode(data, decode_choices=True, scaling=True)
            decoded.append(
                {
                    "id": frame["id"],
                    "name": msg.name,
                    "signals": {k: num(v) for k, v in values.items()},
                    "labels": {
                        k: str(v) for k, v in named.items() if not isinstance(v, (int, float))
                    },
                }
            )
    json.dump({"messages": messages, "decoded": decoded}, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
