#!/usr/bin/env bash
# Instructions per step of one or more arcdem binaries on a workload, counted by valgrind's
# callgrind inside `World::step` only (the workload's set-up and the bench's own code are not
# counted), one thread. The count is the same from run to run on one machine, whatever else the
# machine is doing: on a shared, noisy host (docs/performance.md, "Ninth round") it is the
# yardstick that does not drift, where side-by-side rates scatter by ±25 %. It measures work,
# not time: a change that trades instructions for memory traffic (or the reverse) needs a timed
# check too (scripts/bench_ab.sh).
#
#   scripts/instructions.sh [--steps N] [--workload W] [--top K] BINARY...
#   e.g. scripts/instructions.sh /tmp/old/target/release/arcdem target/release/arcdem
#
# Prints per binary: instructions per step (M), the final state hash (equal hashes: the same
# bits), and, with --top K, the K arcdem_core functions with the most inclusive instructions
# per step. Needs valgrind (Debian package `valgrind`); about 1.5 s of host time per simulated
# OVAL10K step, so the default 20 steps take ~30 s per binary (binaries run two at a time).
set -eu
steps=20; wl=oval10k; top=0
while [[ $# -gt 0 ]]; do
  case $1 in
    --steps) steps=$2; shift 2 ;;
    --workload) wl=$2; shift 2 ;;
    --top) top=$2; shift 2 ;;
    -*) echo "$0: unknown option '$1'" >&2; exit 2 ;;
    *) break ;;
  esac
done
if [[ $# -eq 0 ]]; then
  echo "usage: $0 [--steps N] [--workload W] [--top K] BINARY..." >&2
  exit 2
fi
command -v valgrind > /dev/null || { echo "$0: valgrind not found (apt install valgrind)" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
count() { # k binary
  valgrind --tool=callgrind --toggle-collect='arcdem_core::world::World::step' \
    --callgrind-out-file="$tmp/$1.out" "$2" bench --workload "$wl" --threads 1 \
    --steps "$steps" --warmup 0 --json > "$tmp/$1.json" 2> "$tmp/$1.log" ||
    { echo "$0: $2 failed:" >&2; tail -5 "$tmp/$1.log" >&2; exit 1; }
}
k=0
for b in "$@"; do
  count $k "$b" &
  k=$((k + 1))
  if (( k % 2 == 0 )); then wait; fi
done
wait
k=0
for b in "$@"; do
  python3 - "$tmp/$k" "$b" "$steps" "$top" <<'PY'
import json, re, subprocess, sys
base, binary, steps, top = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
log = open(base + ".log").read()
total = int(re.search(r"Collected : (\d+)", log).group(1))
hash_ = json.load(open(base + ".json")).get("state_hash")
print(f"{binary}: {total / steps / 1e6:.3f} M instructions per step ({steps} steps), state_hash {hash_}")
if top > 0:
    out = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", base + ".out"],
                         capture_output=True, text=True).stdout
    seen = {}
    for line in out.splitlines():
        m = re.match(r"\s*([\d,]+)\s+\([\s\d.]+%\)\s+\S*?:(arcdem_core::.*?)(?: \[.*)?$", line)
        if m and "{{closure}}" not in m.group(2):
            name = m.group(2)
            seen.setdefault(name, int(m.group(1).replace(",", "")))
    for name, ir in sorted(seen.items(), key=lambda x: -x[1])[:top]:
        print(f"  {ir / steps / 1e6:8.3f} M  {name}")
PY
  k=$((k + 1))
done
