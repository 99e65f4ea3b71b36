#!/usr/bin/env bash
# Installs the system packages the project needs on a fresh Debian 12 machine (as root), if
# they are missing. The Rust toolchain and Python 3.11 come with the machine.
set -euo pipefail
need=()
command -v ip >/dev/null || need+=(iproute2)
command -v unshare >/dev/null || need+=(util-linux)
command -v cc >/dev/null || need+=(gcc)
command -v c++ >/dev/null || need+=(g++)
command -v python3.11 >/dev/null || command -v python3 >/dev/null || need+=(python3 python3-venv)
# Visual odometry: the `opencv` crate links the system OpenCV 4.6 and generates its bindings
# with libclang.
[ -f /usr/include/opencv4/opencv2/core.hpp ] || need+=(libopencv-dev)
ls /usr/lib/llvm-*/lib/libclang.so* >/dev/null 2>&1 || need+=(clang libclang-dev)
# The click UI's browser test: Debian's Chromium and its WebDriver (selenium drives them).
command -v chromium >/dev/null || need+=(chromium)
command -v chromedriver >/dev/null || need+=(chromium-driver)
# Packet loss injected on the private namespace's loopback (the fault tests, evaluation_dds.py
# --drop-percent): nftables' numgen (this kernel has no netem).
command -v nft >/dev/null || need+=(nftables)
# The DDS-security keystore (launch_scripts/make_keystore.sh, test_security.py).
command -v openssl >/dev/null || need+=(openssl)
if [ ${#need[@]} -gt 0 ]; then
  echo "[install_deps] apt-get install ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${need[@]}"
fi
command -v cargo >/dev/null || { echo "[install_deps] cargo not found: install the Rust toolchain (rustup)"; exit 1; }
# The test command checks formatting and lints.
for c in rustfmt clippy; do
  cargo "${c/rustfmt/fmt}" --version >/dev/null 2>&1 || { echo "[install_deps] rustup component add $c"; rustup component add "$c"; }
done
echo "[install_deps] system packages ok"
