#!/usr/bin/env bash
# 2 threads against 1, measured so that the host's swings cancel: each 2-thread run sits
# between two 1-thread runs of the same workload (one after another on an otherwise idle
# 2-core machine), its ratio is its rate over the mean of the two around it; REPS triplets per
# workload. Prints one line per triplet and a Markdown table of the medians; raw JSON lines
# (the first names the commit) go to ${OUT:-target/threads}/results.jsonl.
#
#   scripts/thread_scaling.sh                       disc10k and oval10k, REPS=3
#   WORKLOADS=oval10k REPS=5 scripts/thread_scaling.sh
set -eu
default_out=target/threads
source "$(dirname "$0")/triplets.sh"
table=$(mktemp); trap 'rm -f "$table"' EXIT
for wl in ${WORKLOADS:-disc10k oval10k}; do
  for r in $(seq "$reps"); do
    a=$(rate "$wl" 1); t=$(rate "$wl" 2); b=$(rate "$wl" 1)
    q=$(python3 -c "print('%.3f' % ($t / (($a + $b) / 2)))")
    echo "$wl: 2 threads $t M/s between 1 thread $a and $b: $q" >&2
    echo "$wl $t $a $b $q" >> "$table"
  done
done
python3 - "$table" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
print("| workload | 2 threads / 1 (median of the triplets' ratios) | each triplet | 2 threads (M/s), median | 1 thread around it (M/s), median |")
print("|---|---|---|---|---|")
for wl in dict.fromkeys(r[0] for r in rows):
    rs = [r for r in rows if r[0] == wl]
    around = statistics.median((float(r[2]) + float(r[3])) / 2 for r in rs)
    print(f"| {wl} | {statistics.median(float(r[4]) for r in rs):.3f} | {', '.join(r[4] for r in rs)} | {statistics.median(float(r[1]) for r in rs):.2f} | {around:.2f} |")
PY
