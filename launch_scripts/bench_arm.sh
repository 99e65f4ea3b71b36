#!/usr/bin/env bash
# Benchmarks of the compliant arm (paper sec. IV), printed, not asserted:
#   (a) in process: real-time factor of sim + impedance (rtf_bench, composition::ArmLoop);
#   (b) over DDS, lock step: mock_hardware + arm_impedance for LOCKSTEP_S (20) s of wall time:
#       steps/s (= real-time factor x 1000), command round trip p50/p99/max, missed deadlines;
#   (c) over DDS, realtime mode for REALTIME_S (60) s: wake lateness p50/p99/max, missed
#       deadlines. The machine is the first line rtf_bench prints.
# Every DDS process runs inside one private loopback-only network namespace per run
# (launch_scripts/netns_run.sh); the nodes are stopped by their PIDs (SIGTERM, then waited for).
#   usage: launch_scripts/bench_arm.sh      (env: LOCKSTEP_S, REALTIME_S, REPORT_PERIOD_S)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
LOCKSTEP_S="${LOCKSTEP_S:-20}"
REALTIME_S="${REALTIME_S:-60}"
REPORT_PERIOD_S="${REPORT_PERIOD_S:-5}"

cargo build --locked -p benchmarks --bin rtf_bench -p mock_hardware --bin mock_hardware \
  -p arm_impedance --bin arm_impedance
bin="${CARGO_TARGET_DIR:-$repo/target}/debug"
logs="$(mktemp -d)"
trap 'rm -rf "$logs"' EXIT

echo "== (a) in process: sim + impedance (rtf_bench)"
"$bin/rtf_bench"

# run_pair MODE SECONDS: arm_impedance, then mock_hardware, in one namespace; stop both by PID.
run_pair() {
  local mode="$1" seconds="$2"
  launch_scripts/netns_run.sh bash -c '
    set -u
    bin="$1"; logs="$2"; mode="$3"; seconds="$4"; period="$5"
    "$bin/arm_impedance" --ros-args -r __node:=bench_arm_impedance >"$logs/arm_impedance.log" 2>&1 &
    imp=$!
    "$bin/mock_hardware" --ros-args -r __node:=bench_mock_hardware -p "mode:=$mode" \
      -p "report_period_s:=$period" >"$logs/mock_hardware.log" 2>&1 &
    hw=$!
    sleep "$seconds"
    # The hardware first (its last report must not count the controller going away).
    kill -TERM "$hw"; wait "$hw" || true
    kill -TERM "$imp"; wait "$imp" || true
  ' bench "$bin" "$logs" "$mode" "$seconds" "$REPORT_PERIOD_S"
}

echo
echo "== (b) over DDS, lockstep, ${LOCKSTEP_S} s wall (report every ${REPORT_PERIOD_S} s; the first includes discovery)"
run_pair lockstep "$LOCKSTEP_S"
grep -E 'Lockstep:' "$logs/mock_hardware.log" || { echo "no report; mock_hardware log:"; cat "$logs/mock_hardware.log"; }
grep -E 'WARN|ERROR' "$logs/arm_impedance.log" | head -5 || true

echo
echo "== (c) over DDS, realtime, ${REALTIME_S} s wall (report every ${REPORT_PERIOD_S} s)"
run_pair realtime "$REALTIME_S"
grep -E 'Realtime:' "$logs/mock_hardware.log" || { echo "no report; mock_hardware log:"; cat "$logs/mock_hardware.log"; }
grep -E 'WARN|ERROR' "$logs/arm_impedance.log" | head -5 || true
