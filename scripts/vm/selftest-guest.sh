#!/usr/bin/env bash
# The part of scripts/test.d/50-vcan-selftest that runs with vcan0 (natively or in the vcan VM,
# through scripts/vcan-run): the environment the runner promises, can-utils over the kernel's
# SocketCAN, the Python AF_CAN checks. Writes candump's log to $VCAN_RUN_OUT for the host to
# check. Prints one line per check and exits 1 when any failed.
# Usage: selftest-guest.sh PYTHON   (an interpreter path: pyenv's shims take ~10 s under TCG)
# shellcheck disable=SC2317 # the checks are called through check()
set -u
py="${1:?usage: selftest-guest.sh PYTHON}"
out="${VCAN_RUN_OUT:?VCAN_RUN_OUT must name the writable output dir}"
here="$(dirname "$0")"
failed=0

check() { # check NAME CMD...: runs CMD, prints ok/FAIL
  local name="$1"
  shift
  if "$@"; then
    echo "  ok   $name"
  else
    echo "  FAIL $name"
    failed=$((failed + 1))
  fi
}

echo "vcan selftest: mode=${VCAN_RUN_MODE_USED:-unknown}, kernel $(uname -r), cwd $(pwd)"

vcan_details() { ip -details link show dev vcan0 | grep -qw vcan && ip link show dev vcan0 | grep -q '[<,]UP[,>]'; }
check "ip -details link show vcan0: a vcan interface, up" vcan_details

mounts() { [ -r /proc/self/status ] && [ -d /sys/class/net/vcan0 ] && [ -c /dev/null ] && [ -e /dev/fd/1 ]; }
check "/proc, /sys, /dev and /dev/fd are there" mounts

tmp_writable() { local f; f="$(mktemp)" && echo x >"$f" && [ "$(cat "$f")" = x ] && rm -f "$f"; }
check "/tmp is writable" tmp_writable

check "VCAN_SELFTEST_TOKEN came through the environment intact" \
  test "${VCAN_SELFTEST_TOKEN:-}" = $'a b\n"c"$d'

# candump listens for one frame; cansend repeats until candump has it (it may not listen yet).
candump_roundtrip() {
  local pid
  candump -L -n 1 -T 5000 vcan0 >"$out/candump.log" &
  pid=$!
  for _ in $(seq 50); do
    cansend vcan0 123#DEADBEEF || return 1
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  wait "$pid" && grep -q ' vcan0 123#DEADBEEF$' "$out/candump.log"
}
check "candump -L vcan0 sees cansend vcan0 123#DEADBEEF" candump_roundtrip

"$py" "$here/can_selftest.py" vcan0 || failed=$((failed + 1))
exit $((failed > 0))
