#!/usr/bin/env bash
# Proves the README's test command on a fresh machine, as far as one machine can: a clean clone
# of the committed HEAD (nothing uncommitted, no target/, no .venv) in a new temporary
# directory, with an empty CARGO_HOME (no registry, index or git cache: every crate is
# downloaded again) and an empty pip cache, then `bash launch_scripts/test.sh` in it. The Rust
# toolchain (RUSTUP_HOME) and the apt packages of the machine are kept: they are what a fresh
# machine of this kind has or what install_deps.sh installs.
#   usage: launch_scripts/fresh_machine_check.sh [--keep] [COMMAND ...]
#          (default command: bash launch_scripts/test.sh; --keep leaves the directory for a look)
# Prints the elapsed time and exits with the command's status.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
keep=0
if [ "${1:-}" = "--keep" ]; then keep=1; shift; fi
[ $# -gt 0 ] || set -- bash launch_scripts/test.sh
work="$(mktemp -d "${TMPDIR:-/tmp}/epc_fresh.XXXXXX")"
cleanup() { if [ "$keep" = 1 ]; then echo "[fresh] kept $work"; else rm -rf "$work"; fi; }
trap cleanup EXIT
git -C "$repo" rev-parse --verify HEAD >/dev/null
echo "[fresh] clean clone of $(git -C "$repo" rev-parse --short HEAD) into $work/epc"
git clone --quiet --no-hardlinks "$repo" "$work/epc"
mkdir -p "$work/cargo_home" "$work/pip_cache"
export CARGO_HOME="$work/cargo_home"          # empty: no registry cache
export RUSTUP_HOME="${RUSTUP_HOME:-$HOME/.rustup}"   # the machine's toolchain
export PIP_CACHE_DIR="$work/pip_cache"        # empty: every wheel downloaded again
unset CARGO_TARGET_DIR VIRTUAL_ENV AMENT_PREFIX_PATH EPC_BIN_DIR EPC_IN_NETNS
cd "$work/epc"
start=$(date +%s)
status=0
"$@" || status=$?
echo "[fresh] '$*' in a clean clone with an empty CARGO_HOME: exit $status after $(( $(date +%s) - start )) s"
exit $status
