#!/usr/bin/env bash
# Installs what is needed and runs the main job: a simulated door opening, end to end over DDS,
# from a click (paper sec. II-A, III, VIII-C, IX): mock_hardware stands ~1 m in front of Right
# Door 1 on its omni base; arm_impedance, kinematics_estimator, cep_controller (with eq. 13),
# base_controller, visual_odometry (its floor camera) and click_ui run on its simulated clock; an
# rclpy client clicks the handle's pixel (click_ui's ~/pixel_to_point), sends the OpenMechanism
# goal with that point (start_hooked = false: approach, hooking, pull) and prints the feedback and
# the result (opening, stop reason, estimated radius). Everything runs in a private loopback-only
# network namespace. EPC_DEMO=hooked starts hooked on the handle instead (the pull alone);
# EPC_BASE=fixed runs the fixed-base stack, hooked. EPC_RECORD=FILE.mcap also records every topic
# of the run into an MCAP file (launch_scripts/record_mcap.py) that ros2 bag and Foxglove open.
#   usage: [EPC_DEMO=click|hooked] [EPC_BASE=moving|fixed] launch_scripts/demo.sh [MECHANISM] [up|left]
#   MECHANISM: a name in urdf/mechanisms (default right_door_1), one under it such as
#   recessed/recessed_right_door, or a mechanism URDF's path (e.g. one urdf/mechanisms/generate.py
#   wrote); the hook orientation defaults to the one the mechanism's file names.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
mechanism="${1:-right_door_1}"
if [ -f "$mechanism" ]; then
  file="$(cd "$(dirname "$mechanism")" && pwd)/$(basename "$mechanism")"
else
  file="$repo/urdf/mechanisms/$mechanism.urdf"
fi
cd "$repo"
[ -f "$file" ] || { echo "no mechanism $mechanism: neither a file nor $file (see urdf/mechanisms/)" >&2; exit 2; }
# start_all.sh and mock_hardware take a repository name or a path: a plain name as it is (the
# logs then say right_door_1), anything else as the absolute path.
if [[ "$mechanism" == */* || "$file" != "$repo/urdf/mechanisms/$mechanism.urdf" ]]; then
  mechanism="$file"
fi
hook="${2:-$(sed -n 's/.*<epc_mechanism[^>]* hook="\([a-z]*\)".*/\1/p' "$file" | head -n 1)}"
bash launch_scripts/install_deps.sh
bash launch_scripts/setup_python.sh "$repo/.venv"
cargo build --locked -p mock_hardware -p arm_impedance -p kinematics_estimator -p cep_controller -p base_controller -p visual_odometry -p click_ui
export AMENT_PREFIX_PATH="$repo/.venv" EPC_LOG_DIR="$repo/out/logs"
demo="${EPC_DEMO:-click}"
[ "${EPC_BASE:-moving}" = fixed ] && demo=hooked
case "$demo" in
  click) export EPC_START_BACK_M=0.45; client_args=(--click) ;;
  hooked) client_args=() ;;
  *) echo "EPC_DEMO=$demo: expected click or hooked" >&2; exit 2 ;;
esac
echo "== opening $mechanism with the hook $hook, base ${EPC_BASE:-moving}, from ${demo/click/a click ~1 m away} (logs in out/logs)"
bash launch_scripts/netns_run.sh bash -c '
  launch_scripts/start_all.sh "$1" & stack=$!
  if [ -n "$4" ]; then "$2/.venv/bin/python" launch_scripts/record_mcap.py --out "$4" & recorder=$!; fi
  "$2/.venv/bin/python" launch_scripts/open_mechanism.py --hook "$3" "${@:5}"; rc=$?
  if [ -n "$4" ]; then kill -INT "$recorder"; wait "$recorder" || rc=1; fi
  kill -TERM "$stack"; wait "$stack" 2>/dev/null
  exit $rc' demo "$mechanism" "$repo" "$hook" "${EPC_RECORD:-}" "${client_args[@]}"
