#!/usr/bin/env bash
# Instructions per step of one or more arcdem binaries on a workload, counted by valgrind's
# callgrind inside `World::step` only (the workload's set-up and the bench's own code are not
# counted), one thread. The count is the same from run to run on one machine, whatever else the
# machine is doing: on a shared, noisy host (docs/performance.md, "Ninth round") it is the
# yardstick that does not drift, where side-by-side rates scatter by ±25 %. It measures work,
# not time: a change that trades instructions for memory traffic (or the reverse) needs a timed
# check too (scripts/bench_ab.sh).
#
#   scripts/instructions.sh [--steps N] [--workload W] [--top K] [--lines K] BINARY...
#   e.g. scripts/instructions.sh /tmp/old/target/release/arcdem target/release/arcdem
#
# Each binary runs twice, N + 1 steps and 1 step (no warm-up), and the difference is divided by
# N: the steady steps only (the first step of a loaded pack builds the neighbour list and finds
# the lens and junction hints without any). Prints per binary: instructions per step (M), the
# initial and final state hashes (equal initial hashes: the same pack; equal final hashes: the
# same bits),
# and, with --top K, the K arcdem_core functions with the most inclusive instructions per step;
# with --lines K, the K source lines with the most instructions of their own per step, the
# closures' code given to the lines of the pass that wrote it (scripts/instructions_by_line.py,
# which also reads the outputs KEEP=DIR keeps).
# Needs valgrind (Debian package `valgrind`); OVAL10K takes ≈ 1.5 s of host time per simulated
# step plus ≈ 20 s of set-up per run, so the default 20 steps take about a minute per binary
# (the runs go two at a time).
set -eu
steps=20; wl=oval10k; top=0; lines=0
need() { # option, remaining argument count
  if [[ $2 -lt 2 ]]; then echo "$0: $1 needs a value" >&2; exit 2; fi
}
while [[ $# -gt 0 ]]; do
  case $1 in
    --steps) need "$1" $#; steps=$2; shift 2 ;;
    --workload) need "$1" $#; wl=$2; shift 2 ;;
    --top) need "$1" $#; top=$2; shift 2 ;;
    --lines) need "$1" $#; lines=$2; shift 2 ;;
    -*) echo "$0: unknown option '$1'" >&2; exit 2 ;;
    *) break ;;
  esac
done
if [[ $# -eq 0 ]]; then
  echo "usage: $0 [--steps N] [--workload W] [--top K] [--lines K] BINARY..." >&2
  exit 2
fi
if ! [[ $steps =~ ^[1-9][0-9]*$ ]]; then echo "$0: --steps must be a positive integer, got '$steps'" >&2; exit 2; fi
if ! [[ $top =~ ^[0-9]+$ ]]; then echo "$0: --top must be an integer, got '$top'" >&2; exit 2; fi
if ! [[ $lines =~ ^[0-9]+$ ]]; then echo "$0: --lines must be an integer, got '$lines'" >&2; exit 2; fi
command -v valgrind > /dev/null || { echo "$0: valgrind not found (apt install valgrind)" >&2; exit 2; }
# KEEP=DIR keeps the callgrind outputs (DIR/K-long.out, DIR/K-short.out for the K-th binary)
if [[ -n ${KEEP:-} ]]; then mkdir -p "$KEEP"; tmp=$KEEP; else tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT; fi
count() { # name binary steps: one callgrind run, collecting inside World::step only
  valgrind --tool=callgrind --dump-instr=yes --toggle-collect='arcdem_core::world::World::step' \
    --callgrind-out-file="$tmp/$1.out" "$2" bench --workload "$wl" --threads 1 \
    --steps "$3" --warmup 0 --json > "$tmp/$1.json" 2> "$tmp/$1.log" ||
    { echo "$0: $2 failed:" >&2; tail -5 "$tmp/$1.log" >&2; return 1; }
}
jobs_=()
k=0
for b in "$@"; do
  jobs_+=("$k long $b $((steps + 1))" "$k short $b 1")
  k=$((k + 1))
done
fail=0; pids=()
for j in "${jobs_[@]}"; do
  read -r kk kind b n <<< "$j"
  count "$kk-$kind" "$b" "$n" &
  pids+=($!)
  if (( ${#pids[@]} == 2 )); then
    for p in "${pids[@]}"; do wait "$p" || fail=1; done
    pids=()
  fi
done
for p in "${pids[@]}"; do wait "$p" || fail=1; done
if (( fail )); then exit 1; fi
k=0
for b in "$@"; do
  python3 - "$tmp/$k" "$b" "$steps" "$top" <<'PY'
import json, re, subprocess, sys
base, binary, steps, top = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
def collected(kind):
    m = re.search(r"Collected : (\d+)", open(f"{base}-{kind}.log").read())
    if not m or int(m.group(1)) == 0:
        sys.exit(f"{binary}: callgrind collected nothing inside World::step (renamed or inlined?)")
    return int(m.group(1))
long_, short = collected("long"), collected("short")
hashes = json.load(open(f"{base}-long.json"))
print(f"{binary}: {(long_ - short) / steps / 1e6:.3f} M instructions per step "
      f"(steps 2 to {steps + 1}), initial_state_hash {hashes.get('initial_state_hash')}, "
      f"state_hash {hashes.get('state_hash')}")
if top > 0:
    def inclusive(kind):
        out = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100",
                              f"{base}-{kind}.out"], capture_output=True, text=True, check=True).stdout
        # a function is listed once per source file its lines come from (inlined code), its
        # own entry the largest, which holds the others: keep the largest per name (so the
        # monomorphised copies of one generic function, which share a name, show as the
        # largest copy)
        found = {}
        for line in out.splitlines():
            m = re.match(r"\s*([\d,]+)\s+(?:\([\s\d.]+%\)\s+)?\S*?:(<?arcdem_core::\S.*?)(?: \[.*)?$", line)
            if m and "{{closure}}" not in m.group(2):
                name, ir = m.group(2), int(m.group(1).replace(",", ""))
                found[name] = max(found.get(name, 0), ir)
        return found
    a, b = inclusive("long"), inclusive("short")
    per = {k: (v - b.get(k, 0)) / steps for k, v in a.items()}
    for name, ir in sorted(per.items(), key=lambda x: -x[1])[:top]:
        print(f"  {ir / 1e6:8.3f} M  {name}")
PY
  if (( lines > 0 )); then
    python3 "$(dirname "$0")/instructions_by_line.py" "$b" "$tmp/$k-long.out" "$tmp/$k-short.out" \
      "$steps" "$lines" | tail -n +2 | sed 's/^/  /'
  fi
  k=$((k + 1))
done
