#!/usr/bin/env bash
# Starts every node of the fixed-base pulling stack on simulated time: mock_hardware (hooked on
# MECHANISM at target position 2, lock step), arm_impedance (1 kHz), kinematics_estimator (5 Hz)
# and cep_controller (10 Hz, action `open_mechanism`), with the base pose from the simulation's
# ground truth (`odom:=ground_truth/odom`: the base is fixed). Runs until SIGINT or
# SIGTERM, then stops the nodes it started, by PID. Logs go to $EPC_LOG_DIR (default out/logs).
#   usage: launch_scripts/start_all.sh [MECHANISM] [-- EXTRA ROS ARGS FOR EVERY NODE]
# MECHANISM: a name in urdf/mechanisms (default right_door_1) or a URDF path.
# DDS: run it inside launch_scripts/netns_run.sh to keep traffic on a private loopback.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
bin="${EPC_BIN_DIR:-${CARGO_TARGET_DIR:-$repo/target}/debug}"
mechanism="${1:-right_door_1}"
shift || true
[ "${1:-}" = "--" ] && shift
logs="${EPC_LOG_DIR:-$repo/out/logs}"
mkdir -p "$logs"
for b in mock_hardware arm_impedance kinematics_estimator cep_controller; do
  [ -x "$bin/$b" ] || { echo "$bin/$b is not built: cargo build" >&2; exit 1; }
done
pids=()
stop() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
}
trap stop EXIT
trap 'exit 0' INT TERM
sim=(--ros-args -p use_sim_time:=true "$@")
"$bin/mock_hardware" --ros-args -p "mechanism:=$mechanism" "$@" >"$logs/mock_hardware.log" 2>&1 & pids+=($!)
"$bin/arm_impedance" "${sim[@]}" >"$logs/arm_impedance.log" 2>&1 & pids+=($!)
"$bin/kinematics_estimator" "${sim[@]}" -r odom:=ground_truth/odom >"$logs/kinematics_estimator.log" 2>&1 & pids+=($!)
"$bin/cep_controller" "${sim[@]}" -r odom:=ground_truth/odom >"$logs/cep_controller.log" 2>&1 & pids+=($!)
echo "started mock_hardware ($mechanism), arm_impedance, kinematics_estimator, cep_controller: PIDs ${pids[*]}; logs in $logs"
wait -n "${pids[@]}" || true
echo "a node exited; stopping the others" >&2
exit 1
