#!/usr/bin/env python3
"""Packet loss injected into DDS (issue 11, section 3): an nftables rule in the private network
namespace (launch_scripts/netns_run.sh) drops each UDP datagram that arrives there with the given
probability (nft `numgen random`, per datagram, on the input hook, so the sender's `sendto`
succeeds as it would on a lossy link; multicast discovery and unicast data alike). This
machine's kernel has no `netem` (CONFIG_NET_SCH_NETEM is not set), so latency cannot be
injected with the kernel's tools; loss can.

Refuses to run outside netns_run.sh (EPC_IN_NETNS=1): it never touches the host's firewall.

    launch_scripts/netns_run.sh .venv/bin/python launch_scripts/netfault.py loss 5   # 5 % of datagrams
    launch_scripts/netns_run.sh .venv/bin/python launch_scripts/netfault.py clear

(one namespace per netns_run.sh call: use it from the process that runs the stack, e.g.
`evaluation_dds.py --drop-percent 5`, or import `udp_loss` in a test).
"""
import contextlib
import os
import shutil
import subprocess
import sys

TABLE = "epc_faults"


def _nft(*args, stdin=None):
    if os.environ.get("EPC_IN_NETNS") != "1":
        raise RuntimeError("netfault: not inside launch_scripts/netns_run.sh (EPC_IN_NETNS=1); refusing to change "
                           "this namespace's firewall")
    nft = shutil.which("nft") or "/usr/sbin/nft"
    out = subprocess.run([nft, *args], input=stdin, text=True, capture_output=True)
    if out.returncode != 0:
        raise RuntimeError(f"nft {' '.join(args)}: {out.stderr.strip()} (installed by launch_scripts/install_deps.sh)")
    return out.stdout


def clear():
    """Remove the loss rule (no-op if there is none)."""
    if TABLE in _nft("list", "tables"):
        _nft("delete", "table", "inet", TABLE)


def set_udp_loss(percent):
    """Drop `percent` % (0 < percent <= 100, 0.01 % steps) of the UDP datagrams arriving in this
    namespace; replaces any earlier rule."""
    if not 0.0 < percent <= 100.0:
        raise ValueError(f"loss {percent} % not in (0, 100]")
    clear()
    per_10k = round(percent * 100)
    _nft("-f", "-", stdin=(
        f"table inet {TABLE} {{\n"
        "  chain input {\n"
        "    type filter hook input priority 0; policy accept;\n"
        f"    meta l4proto udp numgen random mod 10000 < {per_10k} counter drop\n"
        "  }\n"
        "}\n"))


def dropped():
    """Datagrams the rule has dropped so far (0 without a rule)."""
    if TABLE not in _nft("list", "tables"):
        return 0
    text = _nft("list", "table", "inet", TABLE)
    words = text.split()
    return int(words[words.index("packets") + 1]) if "packets" in words else 0


@contextlib.contextmanager
def udp_loss(percent):
    """`set_udp_loss(percent)` for the `with` block, then clear."""
    set_udp_loss(percent)
    try:
        yield
    finally:
        clear()


def main(argv):
    if len(argv) == 2 and argv[0] == "loss":
        set_udp_loss(float(argv[1]))
        print(f"dropping {float(argv[1])} % of UDP datagrams in this namespace")
    elif argv == ["clear"]:
        clear()
    elif argv == ["show"]:
        print(f"dropped so far: {dropped()}")
    else:
        print("usage: netfault.py loss PERCENT | clear | show", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
