#!/usr/bin/env bash
# Installs what is needed and runs the main job: a simulated door opening, end to end over DDS.
# mock_hardware starts hooked on Right Door 1 (target position 2) on its omni base;
# arm_impedance, kinematics_estimator, cep_controller (with eq. 13), base_controller and
# visual_odometry (its floor camera) run on its
# simulated clock; an rclpy client sends the OpenMechanism goal and prints the feedback and the
# result (opening, stop reason, estimated radius). Everything runs in a private loopback-only
# network namespace. EPC_BASE=fixed runs the fixed-base stack instead. EPC_RECORD=FILE.mcap also
# records every topic of the run into an MCAP file (launch_scripts/record_mcap.py) that ros2 bag
# and Foxglove open.
#   usage: [EPC_BASE=moving|fixed] launch_scripts/demo.sh [MECHANISM] [up|left]
#   (default right_door_1; the hook orientation defaults to the one the mechanism's file names)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
mechanism="${1:-right_door_1}"
file="$repo/urdf/mechanisms/$mechanism.urdf"
[ -f "$file" ] || { echo "no mechanism $file (see urdf/mechanisms/)" >&2; exit 2; }
hook="${2:-$(sed -n 's/.*<epc_mechanism[^>]* hook="\([a-z]*\)".*/\1/p' "$file" | head -n 1)}"
bash launch_scripts/install_deps.sh
bash launch_scripts/setup_python.sh "$repo/.venv"
cargo build --locked -p mock_hardware -p arm_impedance -p kinematics_estimator -p cep_controller -p base_controller -p visual_odometry -p click_ui
export AMENT_PREFIX_PATH="$repo/.venv" EPC_LOG_DIR="$repo/out/logs"
echo "== opening $mechanism with the hook $hook, base ${EPC_BASE:-moving} (logs in out/logs)"
bash launch_scripts/netns_run.sh bash -c '
  launch_scripts/start_all.sh "$1" & stack=$!
  if [ -n "$4" ]; then "$2/.venv/bin/python" launch_scripts/record_mcap.py --out "$4" & recorder=$!; fi
  "$2/.venv/bin/python" launch_scripts/open_mechanism.py --hook "$3"; rc=$?
  if [ -n "$4" ]; then kill -INT "$recorder"; wait "$recorder" || rc=1; fi
  kill -TERM "$stack"; wait "$stack" 2>/dev/null
  exit $rc' demo "$mechanism" "$repo" "$hook" "${EPC_RECORD:-}"
