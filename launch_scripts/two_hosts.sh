#!/usr/bin/env bash
# Two hosts on one machine (issue 11, section 5): two private network namespaces joined by a veth
# pair, the "robot" (mock_hardware and arm_impedance: the hardware and its 1 kHz lock step stay on
# one host) and the "operator" (base_controller, visual_odometry, kinematics_estimator,
# cep_controller, click_ui and the UI). Each namespace has loopback and its end of the veth,
# with private addresses (robot 10.77.0.1/30 on epc_robot, operator 10.77.0.2/30 on
# epc_operator) and the multicast route 224.0.0.0/4 through the veth; there is no other interface
# and no other route, so nothing can reach any other address (no eth0, no host network).
#   usage: launch_scripts/netns_run.sh launch_scripts/two_hosts.sh [MECHANISM] [-- EXTRA ROS ARGS]
#          launch_scripts/two_hosts.sh drop SECONDS    # the link down for SECONDS, then up again
#          launch_scripts/two_hosts.sh exec robot|operator COMMAND [ARGS...]
# start (the first form) must run inside launch_scripts/netns_run.sh (EPC_IN_NETNS=1, as root): the
# namespace it runs in plays the host EPC_HERE names (robot, the default, or operator); the other
# host's namespace is created as a child (an `unshare --net sleep infinity` holder, entered with
# nsenter). It then starts the robot's share of the stack in the robot namespace (start_all.sh with
# EPC_NODES="mock_hardware arm_impedance"), and once that is up the operator's share in the
# operator namespace (EPC_NODES = the others), each start_all.sh with the environment given here
# (EPC_BASE, EPC_PERCEPTION, EPC_START_BACK_M, EPC_NAMESPACE, ...; EPC_HOST_NETWORK is refused).
# Prints `two hosts up: ...` when both are up, and writes $EPC_LOG_DIR/two_hosts.env (the two
# namespaces as /proc/PID/ns/net paths, the interfaces and addresses) for `drop` and `exec`. Runs
# until SIGINT or SIGTERM, then stops both start_all.sh (by PID; each stops its nodes) and the
# holder; the veth pair goes with the namespace.
# drop SECONDS (from any namespace, as root; reads $EPC_LOG_DIR/two_hosts.env): `ip link set
# <end> down`, sleep SECONDS, `ip link set <end> up`, and restores the multicast routes (a link
# set down loses them). EPC_DROP_END=robot (default) or operator: which end is set down; the
# other end sees NO-CARRIER. Either host keeps its own traffic: the local address stays (the
# kernel keeps its `local` route) and loopback multicast stays. Prints `link down at T` and
# `link up at T` (wall clock, s since the epoch).
# exec HOST COMMAND: runs COMMAND in that host's namespace (e.g. launch_scripts/open_mechanism.py
# --click on the operator, or `ip -s link`).
# Logs: $EPC_LOG_DIR (default out/logs): the nodes' logs, two_hosts_robot.log and
# two_hosts_operator.log (each start_all.sh's output).
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
logs="${EPC_LOG_DIR:-$repo/out/logs}"
state="$logs/two_hosts.env"
robot_if=epc_robot operator_if=epc_operator
robot_ip=10.77.0.1 operator_ip=10.77.0.2

# The namespaces of a running start, from its state file.
load_state() {
  [ -r "$state" ] || { echo "$state: not found (is two_hosts.sh running with this EPC_LOG_DIR?)" >&2; exit 1; }
  # shellcheck disable=SC1090
  . "$state"
  [ -e "$robot_ns" ] && [ -e "$operator_ns" ] || { echo "$state: its namespaces are gone" >&2; exit 1; }
}

case "${1:-}" in
  drop)
    [ $# -eq 2 ] || { echo "usage: $0 drop SECONDS" >&2; exit 2; }
    load_state
    case "${EPC_DROP_END:-robot}" in
      robot) ns=$robot_ns dev=$robot_if ;;
      operator) ns=$operator_ns dev=$operator_if ;;
      *) echo "EPC_DROP_END=$EPC_DROP_END: expected robot or operator" >&2; exit 2 ;;
    esac
    link_up() {
      nsenter --net="$ns" ip link set "$dev" up
      nsenter --net="$robot_ns" ip route replace 224.0.0.0/4 dev "$robot_if"
      nsenter --net="$operator_ns" ip route replace 224.0.0.0/4 dev "$operator_if"
    }
    trap 'link_up 2>/dev/null || true' EXIT  # up again even when interrupted
    trap 'exit 1' INT TERM
    nsenter --net="$ns" ip link set "$dev" down
    echo "link down at $(date +%s.%N) ($dev)"
    sleep "$2"
    nsenter --net="$ns" ip link set "$dev" up
    echo "link up at $(date +%s.%N) ($dev)"
    link_up
    trap - EXIT
    exit 0 ;;
  exec)
    [ $# -ge 3 ] || { echo "usage: $0 exec robot|operator COMMAND [ARGS...]" >&2; exit 2; }
    load_state
    case "$2" in
      robot) ns=$robot_ns ;;
      operator) ns=$operator_ns ;;
      *) echo "$2: expected robot or operator" >&2; exit 2 ;;
    esac
    shift 2
    exec nsenter --net="$ns" "$@" ;;
esac

if [ "${EPC_IN_NETNS:-}" != "1" ]; then
  echo "two_hosts.sh must run inside launch_scripts/netns_run.sh (EPC_IN_NETNS=1): it changes the namespace it runs in" >&2
  exit 2
fi
[ "${EPC_HOST_NETWORK:-}" != "1" ] || { echo "two_hosts.sh: EPC_HOST_NETWORK=1 is not supported" >&2; exit 2; }
[ "$(id -u)" = "0" ] || { echo "two_hosts.sh: needs root (nsenter)" >&2; exit 2; }
here="${EPC_HERE:-robot}"
case "$here" in robot|operator) ;; *) echo "EPC_HERE=$here: expected robot or operator" >&2; exit 2 ;; esac
[ -z "$(ip -o link show | grep -v ': lo:' || true)" ] || {
  echo "two_hosts.sh: this namespace has interfaces other than lo: $(ip -o link show | cut -d: -f2 | tr -d ' ' | tr '\n' ' ')" >&2; exit 2; }
mkdir -p "$logs"
rm -f "$state"

holder="" robot_start="" operator_start=""
stop() {
  local p
  for p in $robot_start $operator_start; do kill -TERM "$p" 2>/dev/null || true; done
  for p in $robot_start $operator_start; do wait "$p" 2>/dev/null || true; done
  [ -n "$holder" ] && { kill -TERM "$holder" 2>/dev/null || true; wait "$holder" 2>/dev/null || true; }
  # The veth pair went with the holder's namespace, and this one's multicast route with it: back
  # to netns_run.sh's loopback route, for whatever runs here next (a test suite).
  ip route replace 224.0.0.0/4 dev lo 2>/dev/null || true
  rm -f "$state"
}
trap stop EXIT
trap 'exit 0' INT TERM

# The other host: a fresh network namespace held by a sleeping process.
unshare --net sleep infinity &
holder=$!
self_ns="/proc/$$/ns/net"
for _ in $(seq 1 100); do
  [ "$(readlink "/proc/$holder/ns/net" 2>/dev/null)" != "$(readlink "$self_ns")" ] && break
  sleep 0.02
done
[ "$(readlink "/proc/$holder/ns/net")" != "$(readlink "$self_ns")" ] || { echo "the holder's namespace did not appear" >&2; exit 1; }
if [ "$here" = robot ]; then robot_ns=$self_ns operator_ns="/proc/$holder/ns/net"
else robot_ns="/proc/$holder/ns/net" operator_ns=$self_ns
fi

# The veth pair, one end in each namespace.
ip link add tmp_robot type veth peer name tmp_operator
if [ "$here" = robot ]; then ip link set tmp_operator netns "$holder"; else ip link set tmp_robot netns "$holder"; fi
setup_end() {  # NS TMPNAME NAME ADDR
  nsenter --net="$1" bash -c "set -e
    ip link set lo up; ip link set lo multicast on
    ip link set $2 name $3
    ip addr add $4/30 dev $3
    ip link set $3 multicast on
    ip link set $3 up
    ip route replace 224.0.0.0/4 dev $3"
}
setup_end "$robot_ns" tmp_robot "$robot_if" "$robot_ip"
setup_end "$operator_ns" tmp_operator "$operator_if" "$operator_ip"
cat >"$state" <<EOF
robot_ns=$robot_ns
operator_ns=$operator_ns
robot_if=$robot_if
operator_if=$operator_if
robot_ip=$robot_ip
operator_ip=$operator_ip
holder_pid=$holder
EOF

# The robot's share first (mock_hardware's lock step with arm_impedance), then the operator's.
robot_nodes="mock_hardware arm_impedance"
operator_nodes="base_controller visual_odometry kinematics_estimator cep_controller click_ui"
[ "${EPC_BASE:-moving}" = fixed ] && operator_nodes="kinematics_estimator cep_controller click_ui"
[ "${EPC_PERCEPTION:-on}" = off ] && operator_nodes="${operator_nodes% click_ui}"
start_share() {  # HOST NS NODES ARGS...
  local host=$1 ns=$2 share=$3
  shift 3
  EPC_NODES="$share" EPC_LOG_DIR="$logs" nsenter --net="$ns" bash "$repo/launch_scripts/start_all.sh" "$@" \
    >"$logs/two_hosts_$host.log" 2>&1 &
}
wait_started() {  # HOST PID
  for _ in $(seq 1 6000); do
    grep -q "^started " "$logs/two_hosts_$1.log" 2>/dev/null && return 0
    kill -0 "$2" 2>/dev/null || { echo "the $1's start_all.sh exited: $logs/two_hosts_$1.log" >&2; tail -5 "$logs/two_hosts_$1.log" >&2; exit 1; }
    sleep 0.1
  done
  echo "the $1's nodes did not start within 600 s: $logs/two_hosts_$1.log" >&2
  exit 1
}
start_share robot "$robot_ns" "$robot_nodes" "$@"
robot_start=$!
wait_started robot "$robot_start"
start_share operator "$operator_ns" "$operator_nodes" "$@"
operator_start=$!
wait_started operator "$operator_start"
echo "two hosts up: robot ($robot_ip on $robot_if, $robot_ns): $robot_nodes (start_all.sh PID $robot_start);" \
  "operator ($operator_ip on $operator_if, $operator_ns): $operator_nodes (start_all.sh PID $operator_start);" \
  "this shell is the $here; logs in $logs; state in $state"
grep -h "^started " "$logs/two_hosts_robot.log" "$logs/two_hosts_operator.log"
# Until a signal, or until either share's start_all.sh ends (every node of it exited).
while kill -0 "$robot_start" 2>/dev/null && kill -0 "$operator_start" 2>/dev/null; do
  sleep 0.5
done
echo "a host's start_all.sh ended: $logs/two_hosts_robot.log, $logs/two_hosts_operator.log" >&2
exit 1
