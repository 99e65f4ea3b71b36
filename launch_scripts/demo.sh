#!/usr/bin/env bash
# Installs what is needed and runs the main job. For now (foundation issue) that is the
# kinematics report: the arm's planar workspace per hook orientation and the torso height that
# maximises it (paper Fig. 7), written to out/workspace_fig7.png, with an IK check.
# The simulated door opening joins here as the roadmap's nodes land.
#   usage: launch_scripts/demo.sh
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
bash launch_scripts/install_deps.sh
cargo build --locked -p epc_kinematics --bin epc_workspace_report
"$repo/target/debug/epc_workspace_report" --out "$repo/out"
