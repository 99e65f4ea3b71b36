#!/usr/bin/env bash
# Starts every node of the pulling stack on simulated time: mock_hardware (hooked on MECHANISM at
# target position 2, lock step), arm_impedance (1 kHz), kinematics_estimator (5 Hz) and
# cep_controller (10 Hz, action `open_mechanism`), and with the moving base (EPC_BASE=moving,
# the default) base_controller (10 Hz, `cmd_vel`) and visual_odometry (20 Hz, on mock_hardware's
# floor camera) with mock_hardware's omni base and the CEP controller's eq. (13). The base pose
# `odom`: with the moving base the visual odometry's (EPC_ODOM=wheel_odom for the wheel odometry
# instead), with the base fixed the simulation's ground truth (`odom:=ground_truth/odom`). Runs until SIGINT or SIGTERM, then stops
# the nodes it started, by PID. Logs go to $EPC_LOG_DIR (default out/logs); the workspace map is
# cached in $EPC_CACHE_DIR (default out/cache), shared by base_controller and cep_controller.
# click_ui (the click-to-3D interface: ~/pixel_to_point, clicked_point) runs beside them on
# mock_hardware's front camera and tilting laser.
#   usage: [EPC_BASE=moving|fixed] [EPC_NAMESPACE=/robot1] [EPC_HOST_NETWORK=1] [EPC_RESPAWN=1] \
#          launch_scripts/start_all.sh [MECHANISM] [-- EXTRA ROS ARGS FOR EVERY NODE]
# A node that exits leaves the others running; EPC_RESPAWN=1 starts it again (after
# EPC_RESPAWN_DELAY_S, default 1 s) with the same arguments, so it rejoins with its parameters
# (e.g. `-- --params-file my_params.yaml`).
# MECHANISM: a name in urdf/mechanisms (default right_door_1) or a URDF path.
# EPC_PERCEPTION=off: no tilting laser, no front camera and no click_ui (a pull that starts
# hooked needs none of them; the lock step runs ~15 % faster without).
# EPC_START_BACK_M=0.45: mock_hardware starts not hooked, the base this far behind the hooked
# start (~1 m from the handle), for an open_mechanism goal with start_hooked = false;
# EPC_APPROACH_TARGET=1..4: cep_controller's approach_target (the paper's target positions).
# EPC_NODES="mock_hardware arm_impedance": start only these of the nodes the settings above select
# (in the same order, each once the previous is ready), e.g. one host's share of the stack
# (launch_scripts/two_hosts.sh); default: all of them.
# EPC_NAMESPACE: a ROS namespace for every node (`-r __ns:=...`); /tf, /tf_static, /clock and
# RViz's /clicked_point stay global, as ROS 2 tools expect.
# DDS: by default the script runs itself inside launch_scripts/netns_run.sh (a private
# loopback-only network namespace: nothing leaves the machine, and only processes started in the
# same namespace see the nodes). EPC_HOST_NETWORK=1 runs on the host network instead, so that
# ros2 CLI, RViz or Foxglove on this machine or the LAN can reach the nodes.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${EPC_IN_NETNS:-}" != "1" ] && [ "${EPC_HOST_NETWORK:-}" != "1" ]; then
  exec bash "$repo/launch_scripts/netns_run.sh" bash "$repo/launch_scripts/start_all.sh" "$@"
fi
bin="${EPC_BIN_DIR:-${CARGO_TARGET_DIR:-$repo/target}/debug}"
mechanism="${1:-right_door_1}"
shift || true
[ "${1:-}" = "--" ] && shift
base="${EPC_BASE:-moving}"
logs="${EPC_LOG_DIR:-$repo/out/logs}"
cache="${EPC_CACHE_DIR:-$repo/out/cache}"
mkdir -p "$logs" "$cache"
nodes=(mock_hardware arm_impedance kinematics_estimator cep_controller)
perception=(-p tilt_laser:=false -p front_camera:=false)
case "${EPC_PERCEPTION:-on}" in
  on) nodes+=(click_ui); perception=() ;;
  off) ;;
  *) echo "EPC_PERCEPTION=$EPC_PERCEPTION: expected on or off" >&2; exit 2 ;;
esac
case "$base" in
  moving) nodes+=(base_controller visual_odometry); odom="${EPC_ODOM:-odom}"; mode=omni; coordinate=true ;;
  fixed) odom=ground_truth/odom; mode=fixed; coordinate=false ;;
  *) echo "EPC_BASE=$base: expected moving or fixed" >&2; exit 2 ;;
esac
if [ -n "${EPC_NODES:-}" ]; then
  for b in $EPC_NODES; do
    case " ${nodes[*]} " in *" $b "*) ;; *) echo "EPC_NODES: $b is not one of ${nodes[*]}" >&2; exit 2 ;; esac
  done
  subset=()
  for b in "${nodes[@]}"; do case " $EPC_NODES " in *" $b "*) subset+=("$b") ;; esac; done
  nodes=("${subset[@]}")
fi
selected() { case " ${nodes[*]} " in *" $1 "*) return 0 ;; esac; return 1; }
for b in "${nodes[@]}"; do
  [ -x "$bin/$b" ] || { echo "$bin/$b is not built: cargo build" >&2; exit 1; }
done
declare -A pid=() runs=()
pids() { local n; for n in "${!pid[@]}"; do echo "${pid[$n]}"; done; }
stop() {
  local p
  for p in $(pids); do kill -TERM "$p" 2>/dev/null || true; done
  for p in $(pids); do wait "$p" 2>/dev/null || true; done
}
trap stop EXIT
trap 'exit 0' INT TERM
ns_args=()
if [ -n "${EPC_NAMESPACE:-}" ]; then
  case "$EPC_NAMESPACE" in /*) ;; *) echo "EPC_NAMESPACE=$EPC_NAMESPACE: must start with /" >&2; exit 2 ;; esac
  ns_args=(-r "__ns:=$EPC_NAMESPACE")
fi
respawn="${EPC_RESPAWN:-0}"
case "$respawn" in 0|1) ;; *) echo "EPC_RESPAWN=$respawn: expected 0 or 1" >&2; exit 2 ;; esac
respawn_delay="${EPC_RESPAWN_DELAY_S:-1}"
sim=(--ros-args -p use_sim_time:=true "${ns_args[@]}" "$@")
ws=(-p "workspace_cache_dir:=$cache")
back=()
[ -n "${EPC_START_BACK_M:-}" ] && back=(-p "start_back_m:=$EPC_START_BACK_M")
target=()
[ -n "${EPC_APPROACH_TARGET:-}" ] && target=(-p "approach_target:=$EPC_APPROACH_TARGET")
# Starts node $1 in the background with its command line (the same at every respawn), its output
# to $logs/$1.log (appended to at a respawn).
launch() {
  local name=$1 redirect=">"
  shift
  [ -n "${runs[$name]:-}" ] && { redirect=">>"; echo "--- respawn ${runs[$name]} at $(date -u +%H:%M:%S) ---" >>"$logs/$name.log"; }
  local args
  case "$name" in
    base_controller) args=("${sim[@]}" "${ws[@]}" -r "odom:=$odom") ;;
    mock_hardware) args=(--ros-args -p "mechanism:=$mechanism" -p "base_mode:=$mode" "${perception[@]}" "${back[@]}" "${ns_args[@]}" "$@") ;;
    kinematics_estimator) args=("${sim[@]}" -r "odom:=$odom") ;;
    cep_controller) args=("${sim[@]}" "${ws[@]}" -p "coordinate_with_base:=$coordinate" -r "odom:=$odom" "${target[@]}") ;;
    *) args=("${sim[@]}") ;;
  esac
  if [ "$redirect" = ">" ]; then "$bin/$name" "${args[@]}" >"$logs/$name.log" 2>&1 &
  else "$bin/$name" "${args[@]}" >>"$logs/$name.log" 2>&1 &
  fi
  pid[$name]=$!
  runs[$name]=$(( ${runs[$name]:-0} + 1 ))
}
# Each node once the previous one is up: started together, a node was sometimes never listed by
# rclpy / `ros2 node list` (Fast DDS missed some of its endpoints for good; docs/node_layer.md,
# "Discovery between rclpy and our nodes").
wait_ready() {  # NAME [TIMEOUT_S]
  for _ in $(seq 1 $(( ${2:-30} * 10 ))); do
    grep -q "ready:" "$logs/$1.log" 2>/dev/null && return 0
    kill -0 "${pid[$1]}" 2>/dev/null || { echo "$1 exited: $logs/$1.log" >&2; exit 1; }
    sleep 0.1
  done
  echo "$1 not ready after ${2:-30} s: $logs/$1.log" >&2
  exit 1
}
if selected base_controller; then
  # First, so that the workspace map is computed once (about 15 s cold) and cep_controller loads
  # it from the cache.
  launch base_controller "$@"; wait_ready base_controller 120
fi
for n in mock_hardware arm_impedance visual_odometry kinematics_estimator cep_controller; do
  if selected "$n"; then launch "$n" "$@"; wait_ready "$n"; fi
done
if selected click_ui; then
  launch click_ui "$@"
fi
where="private network namespace"
[ "${EPC_HOST_NETWORK:-}" = "1" ] && where="host network"
order=()
for n in "${nodes[@]}"; do order+=("${pid[$n]}"); done
echo "started ${nodes[*]} ($mechanism, base $base, odom from $odom, namespace ${EPC_NAMESPACE:-/}, $where): PIDs ${order[*]}; logs in $logs; perception ${EPC_PERCEPTION:-on}; respawn $respawn"
# A node that exits leaves the others running (their safe states: docs/reliability.md); with
# EPC_RESPAWN=1 it is started again after EPC_RESPAWN_DELAY_S with the same arguments (its
# parameters from the command line and any --params-file), and rejoins.
while [ "${#pid[@]}" -gt 0 ]; do
  dead=""; rc=0
  wait -n -p dead $(pids) 2>/dev/null || rc=$?
  [ -n "$dead" ] || continue
  for n in "${!pid[@]}"; do
    [ "${pid[$n]}" = "$dead" ] || continue
    unset "pid[$n]"
    if [ "$respawn" = 1 ]; then
      echo "$n (PID $dead) exited with status $rc; respawning in $respawn_delay s" >&2
      sleep "$respawn_delay"
      launch "$n" "$@"
      echo "$n respawned: PID ${pid[$n]} (start ${runs[$n]})" >&2
    else
      echo "$n (PID $dead) exited with status $rc; the other nodes go on (EPC_RESPAWN=1 restarts it)" >&2
    fi
  done
done
echo "every node has exited" >&2
exit 1
