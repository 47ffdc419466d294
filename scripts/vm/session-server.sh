#!/bin/bash
# The job of a session VM (`scripts/vcan-run --session-start DIR`, docs/vcan-vm.md): runs in the
# guest, chrooted into the host's root, and serves the commands that `scripts/vcan-run` hands it
# (VCAN_RUN_SESSION=DIR), one at a time, so they share one boot.
#
# A request is a directory req/ID of the job share holding run.sh (the command, its environment
# and working directory, as a one-shot VM's). The caller then writes the line "ID" to the
# session's request port (the guest's ttyS3, a FIFO on the host: no polling of the 9p share,
# which costs ~40 ms a look under emulation). This runs it with stdout and stderr to req/ID/out
# and req/ID/err, which the caller streams on the host, writes the exit status to
# req/ID/status, then kills what the command left running and recreates the vcan interfaces,
# so no state carries over to the next command. "cancel ID" kills that command (the caller was
# interrupted or hit its timeout); "stop" ends the session (the VM powers off).
set -u
share=/run/vcan-job
exec >"$share/server.log" 2>&1
ifaces="${VCAN_IFACES:-vcan0}"
keep=" 1 $$ $PPID "
port=/dev/ttyS3
stty -F "$port" raw -echo 2>/dev/null
exec 8<>"$port" || {
  echo "session: cannot open the request port $port"
  exit 125
}

# every process but init, this server and its parent (the chroot's shell); kernel threads have
# no command line
reap() {
  local p c
  for p in /proc/[0-9]*; do
    p="${p#/proc/}"
    [[ "$keep" == *" $p "* ]] && continue
    c=""
    IFS= read -r -d '' c <"/proc/$p/cmdline" 2>/dev/null
    [ -n "$c" ] || continue
    kill -KILL "$p" 2>/dev/null
  done
}

fresh_ifaces() {
  local i
  for i in $ifaces; do
    ip link del dev "$i" 2>/dev/null
    ip link add dev "$i" type vcan && ip link set dev "$i" up || echo "session: cannot recreate $i"
  done
}

# next_line [TIMEOUT]: the next whole line of the port in $line (a line cut by the timeout is
# kept and completed by the next call)
buf=""
next_line() {
  local part=""
  if IFS= read -r ${1:+-t "$1"} part <&8; then
    line="$buf${part%$'\r'}"
    buf=""
    return 0
  fi
  buf+="$part"
  return 1
}

queue=()
stopping=""
echo "session: ready ($(cut -d' ' -f1 /proc/uptime) s after boot)"
: >"$share/ready"
while [ -z "$stopping" ]; do
  if [ "${#queue[@]}" -eq 0 ]; then
    next_line || continue
    case "$line" in
      stop) break ;;
      cancel\ * | "") continue ;;
      *) queue+=("$line") ;;
    esac
  fi
  id="${queue[0]}"
  queue=("${queue[@]:1}")
  d="$share/req/$id"
  [[ "$id" =~ ^[A-Za-z0-9]+$ ]] && [ -f "$d/run.sh" ] || {
    echo "session: no request '$id'"
    continue
  }
  t0="$(cut -d' ' -f1 /proc/uptime)"
  bash --noprofile --norc "$d/run.sh" </dev/null >"$d/out" 2>"$d/err" &
  pid=$!
  while kill -0 "$pid" 2>/dev/null; do
    next_line 0.05 || continue
    case "$line" in
      "cancel $id") kill -KILL "$pid" 2>/dev/null ;;
      stop) stopping=1 && kill -KILL "$pid" 2>/dev/null ;;
      cancel\ * | "") ;;
      *) queue+=("$line") ;;
    esac
  done
  wait "$pid"
  rc=$?
  t1="$(cut -d' ' -f1 /proc/uptime)"
  # the status first (the caller goes on), then the reset, before the next command
  echo "$rc" >"$d/status.tmp" && mv -- "$d/status.tmp" "$d/status"
  reap
  fresh_ifaces
  echo "session: $id exited with $rc (guest uptime: ran $t0 -> $t1 s, reset by $(cut -d' ' -f1 /proc/uptime) s)"
done
echo "session: stop"
