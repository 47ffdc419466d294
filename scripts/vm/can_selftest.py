#!/usr/bin/env python3
"""Checks that the kernel's SocketCAN works on a vcan interface, through Python's AF_CAN sockets.

Run by scripts/test.d/50-vcan-selftest through scripts/vcan-run (natively or in the vcan VM).
Each check sends on one CAN_RAW socket and reads on another, so the frames have gone through the
kernel's CAN core and the vcan driver; the filter and own-message checks pass only when the
kernel really filters. Prints one line per check; exits 1 when any failed.

Usage: can_selftest.py [IFACE]   (default vcan0)
"""

import socket
import struct
import sys

CAN_FRAME = struct.Struct("=IB3x8s")  # struct can_frame: can_id, len, pad, res0, len8_dlc, data
CANFD_FRAME = struct.Struct("=IBBBB64s")  # struct canfd_frame: can_id, len, flags, res0, res1
CAN_FILTER = struct.Struct("=II")  # struct can_filter: can_id, can_mask
TIMEOUT_S = 2.0


def raw_socket(iface, fd=False, filters=None):
    """A CAN_RAW socket bound to `iface`; CAN FD frames enabled with `fd`; kernel filters."""
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.settimeout(TIMEOUT_S)
    if fd:
        s.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FD_FRAMES, 1)
    if filters is not None:
        packed = b"".join(CAN_FILTER.pack(i, m) for i, m in filters)
        s.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FILTER, packed)
    s.bind((iface,))
    return s


def send_classic(s, can_id, data):
    """Sends one classic CAN frame (at most 8 data bytes)."""
    s.send(CAN_FRAME.pack(can_id, len(data), data.ljust(8, b"\0")))


def recv_classic(s):
    """Receives one classic CAN frame as (can_id, data)."""
    can_id, length, data = CAN_FRAME.unpack(s.recv(CAN_FRAME.size))
    return can_id, data[:length]


def check_classic(iface):
    """A standard-id frame arrives unchanged on a second socket."""
    with raw_socket(iface) as tx, raw_socket(iface) as rx:
        send_classic(tx, 0x123, b"\xde\xad\xbe\xef")
        got = recv_classic(rx)
    assert got == (0x123, b"\xde\xad\xbe\xef"), f"received {got!r}"


def check_extended(iface):
    """An extended (29-bit) id keeps its id and the EFF flag."""
    can_id = 0x1ABCDE0F | socket.CAN_EFF_FLAG
    with raw_socket(iface) as tx, raw_socket(iface) as rx:
        send_classic(tx, can_id, bytes(range(8)))
        got = recv_classic(rx)
    assert got == (can_id, bytes(range(8))), f"received {got!r}"


def check_filter(iface):
    """The kernel's CAN_RAW_FILTER drops 0x123 and passes 0x200 to a socket that asks for 0x200."""
    with raw_socket(iface) as tx, raw_socket(iface, filters=[(0x200, 0x7FF)]) as rx:
        send_classic(tx, 0x123, b"\x01")
        send_classic(tx, 0x200, b"\x02")
        got = recv_classic(rx)
    assert got == (0x200, b"\x02"), f"first frame through the filter was {got!r}"


def check_no_own_echo(iface):
    """Without CAN_RAW_RECV_OWN_MSGS a socket does not read back what it sent itself."""
    with raw_socket(iface) as tx:
        tx.settimeout(0.3)
        send_classic(tx, 0x321, b"\x03")
        try:
            got = recv_classic(tx)
        except socket.timeout:
            return
    raise AssertionError(f"the sender read its own frame {got!r}")


def check_fd(iface):
    """A 64-byte CAN FD frame (vcan's MTU is CANFD_MTU) arrives whole."""
    data = bytes((7 * i + 1) % 256 for i in range(64))
    with raw_socket(iface, fd=True) as tx, raw_socket(iface, fd=True) as rx:
        tx.send(CANFD_FRAME.pack(0x456, len(data), 0, 0, 0, data))
        raw = rx.recv(CANFD_FRAME.size)
    assert len(raw) == CANFD_FRAME.size, f"got a {len(raw)}-byte frame, not an FD frame"
    can_id, length, _flags, _r0, _r1, got = CANFD_FRAME.unpack(raw)
    assert (can_id, got[:length]) == (0x456, data), f"received id {can_id:#x}, {length} bytes"


CHECKS = [check_classic, check_extended, check_filter, check_no_own_echo, check_fd]


def main():
    """Runs every check on the interface named by argv[1]; exit status 1 when one failed."""
    iface = sys.argv[1] if len(sys.argv) > 1 else "vcan0"
    failed = 0
    for check in CHECKS:
        name = check.__doc__.split("\n")[0]
        try:
            check(iface)
            print(f"  ok   python: {name}")
        except Exception as e:  # report every failure, whatever it was
            failed += 1
            print(f"  FAIL python: {name}: {type(e).__name__}: {e}")
    sys.stdout.flush()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
