#!/usr/bin/env python3
"""Instructions per step by source line, from two callgrind runs of one binary (N + 1 steps and
1 step, recorded with --dump-instr=yes, as scripts/instructions.sh --lines K makes them).

Each instruction address's own cost (the long run's less the short run's, over N steps) is
given to the innermost line of the project's own source (crates/) that the address was inlined
into, skipping the small helpers whose lines say little by themselves (math.rs's vector
operations, lanes.rs's lane operations): so a closure's cost lands on the lines of the pass
that wrote it, not on `call_mut`. Addresses without such a line are given to their innermost
arcdem function, else to whatever addr2line names (libm's sincos shows as ??:0). The binary
must have been built from this checkout (its debug info names the source files by path).

    scripts/instructions_by_line.py BINARY LONG.out SHORT.out STEPS [TOP] [SKIP,SKIP...]
"""
import collections
import os
import subprocess
import sys

# the project's own source: the crates/ beside this script's folder
CRATES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "crates") + "/"


def costs(path):
    """Self cost per instruction address (the lines after a `calls=` line are the callee's)."""
    cost = collections.Counter()
    last = [0, 0]
    skip = False
    for raw in open(path, errors="replace"):
        line = raw.rstrip("\n")
        if not line:
            continue
        if line[0].isdigit() or line[0] in "+-*":
            parts = line.split()
            vals = []
            for i, p in enumerate(parts[:2]):
                if p == "*":
                    v = last[i]
                elif p[0] in "+-":
                    v = last[i] + int(p, 0)
                else:
                    v = int(p, 0)
                vals.append(v)
            last[: len(vals)] = vals
            if skip:
                skip = False
            elif len(parts) >= 3:
                cost[vals[0]] += int(parts[2])
        elif line.startswith("calls="):
            skip = True
    return cost


def main():
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    binary, long_, short, steps = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    top = int(sys.argv[5]) if len(sys.argv) > 5 else 40
    skip = sys.argv[6].split(",") if len(sys.argv) > 6 else ["/math.rs", "/lanes.rs"]
    a, b = costs(long_), costs(short)
    d = {k: v - b.get(k, 0) for k, v in a.items() if v - b.get(k, 0) > 0}
    addrs = sorted(d)
    out = subprocess.run(
        ["addr2line", "-i", "-f", "-C", "-a", "-e", binary] + [hex(x) for x in addrs],
        capture_output=True, text=True, check=True,
    ).stdout.splitlines()
    chains, cur, i = {}, None, 0
    while i < len(out):
        if out[i].startswith("0x"):
            cur = int(out[i], 16)
            chains[cur] = []
            i += 1
            continue
        chains[cur].append((out[i], out[i + 1] if i + 1 < len(out) else "?"))
        i += 2
    agg = collections.Counter()
    for addr, v in d.items():
        chain = chains.get(addr, [])
        label = None
        for fn, fl in chain:
            if fl.startswith(CRATES) and not any(s in fl for s in skip):
                label = fl[len(CRATES):].split(" ")[0]
                break
        if label is None:
            for fn, fl in chain:
                if "arcdem_core" in fn and not any(x in fn for x in ("math::", "lanes::")):
                    label = fn[-80:]
                    break
        if label is None:
            label = chain[0][1] if chain else "?"
        agg[label] += v
    total = sum(d.values())
    print(f"total {total / steps / 1e6:.3f} M instructions per step")
    for label, v in agg.most_common(top):
        print(f"{v / steps / 1e6:8.3f} M  {label}")


if __name__ == "__main__":
    main()
