#!/usr/bin/env bash
# Runs a command in a private network namespace that has only a loopback interface, with
# multicast on it, so DDS discovery works between the processes started inside and no DDS
# packet can leave the machine or reach another test run. Each invocation gets its own
# namespace: concurrent runs never see each other.
#   usage: launch_scripts/netns_run.sh COMMAND [ARGS...]
# Needs root (or an unprivileged user namespace: falls back to `unshare -rn`).
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 COMMAND [ARGS...]" >&2; exit 2; }
if [ "${EPC_IN_NETNS:-}" = "1" ]; then
  exec "$@"
fi
setup='ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && export EPC_IN_NETNS=1 && exec "$@"'
if [ "$(id -u)" = "0" ]; then
  exec unshare --net -- bash -c "$setup" netns_run "$@"
else
  exec unshare --map-root-user --net -- bash -c "$setup" netns_run "$@"
fi
