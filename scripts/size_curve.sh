#!/usr/bin/env bash
# The size curve against each base, measured so that the host's swings cancel: every size runs
# between two runs of its 10k base (base, size, base, one thread each, one after another on an
# otherwise idle machine) and its ratio is its rate over the mean of the two base rates around
# it; REPS such triplets per size. (Side by side on two cores would not do: a million-particle
# run evicts the 10k base from the shared L3.) Prints one line per triplet and a Markdown table
# of the median ratios; raw JSON lines go to ${OUT:-target/size}/results.jsonl.
#
#   scripts/size_curve.sh                    REPS=3, each run 8-18 s, about 17 minutes in all
#   FAMILIES=oval10k scripts/size_curve.sh   the ovals only (FAMILIES="disc10k oval10k")
# The first line of results.jsonl names the commit the binary was built from.
set -eu
default_out=target/size
source "$(dirname "$0")/triplets.sh"
table=$(mktemp); trap 'rm -f "$table"' EXIT
for base in ${FAMILIES:-disc10k oval10k}; do
  for wl in "${base/10k/1k}" "${base/10k/100k}" "${base/10k/1m}"; do
    for r in $(seq "$reps"); do
      a=$(rate "$base" 1); s=$(rate "$wl" 1); b=$(rate "$base" 1)
      q=$(python3 -c "print('%.3f' % ($s / (($a + $b) / 2)))")
      echo "$wl: $s M/s between $base $a and $b: $q" >&2
      echo "$base $wl $s $a $b $q" >> "$table"
    done
  done
done
python3 - "$table" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
print("| workload | its base | rate (M/s), median | base around it (M/s), median | / base, median | / base, each triplet |")
print("|---|---|---|---|---|---|")
seen = []
for r in rows:
    if r[1] not in seen:
        seen.append(r[1])
for wl in seen:
    rs = [r for r in rows if r[1] == wl]
    med = lambda k: statistics.median(float(r[k]) for r in rs)
    around = statistics.median((float(r[3]) + float(r[4])) / 2 for r in rs)
    print(f"| {wl} | {rs[0][0]} | {med(2):.2f} | {around:.2f} | {med(5):.3f} | {', '.join(r[5] for r in rs)} |")
PY
