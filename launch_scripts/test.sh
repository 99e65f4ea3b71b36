#!/usr/bin/env bash
# Installs what the tests need and runs every test: formatting and lints, Rust unit and
# integration tests (golden CDR, architecture, the docs' parameter tables), then the rclpy
# harness against the Rust nodes. Everything that opens
# DDS runs inside a private loopback-only network namespace (netns_run.sh).
#   usage: launch_scripts/test.sh            (from anywhere; exits non-zero on any failure)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
start=$(date +%s)
step() { echo; echo "== $* ($(( $(date +%s) - start )) s)"; }

step "system packages"
bash launch_scripts/install_deps.sh
step "Python venv with rclpy and epc_msgs"
bash launch_scripts/setup_python.sh "$repo/.venv"
step "cargo fetch (every crate the workspace graph names, before the offline namespace)"
# `cargo metadata` (tests/architecture) resolves the whole workspace, ik_bench's `k` included,
# inside the network namespace: everything must be in CARGO_HOME before we enter it.
cargo fetch --locked
step "cargo fmt --check and clippy (every target, warnings are errors)"
cargo fmt --all -- --check
cargo clippy --locked --offline --workspace --exclude ik_bench --all-targets -- -D warnings
step "cargo build (one dev profile for tests and binaries)"
cargo build --locked --offline --workspace --exclude ik_bench --bins --tests
step "cargo test (in a private network namespace)"
bash launch_scripts/netns_run.sh cargo test --locked --offline --workspace --exclude ik_bench
step "pytest: rclpy harness against the Rust nodes (in a private network namespace)"
export AMENT_PREFIX_PATH="$repo/.venv" EPC_BIN_DIR="${CARGO_TARGET_DIR:-$repo/target}/debug"
bash launch_scripts/netns_run.sh "$repo/.venv/bin/python" -m pytest -q -p no:cacheprovider tests/python \
  --ignore=tests/python/test_two_hosts.py
step "pytest: two hosts (a process of its own: its DDS participant must be made after the veth exists)"
bash launch_scripts/netns_run.sh "$repo/.venv/bin/python" -m pytest -q -p no:cacheprovider tests/python/test_two_hosts.py
step "all tests passed"
