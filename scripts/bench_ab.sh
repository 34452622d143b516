#!/usr/bin/env bash
# Two arcdem binaries side by side on one workload: both run at the same time, one thread each,
# so both see the same machine (on a shared, noisy machine rates from different moments differ
# by ±20 %; the ratio of a side-by-side pair is what to quote). Needs two free cores.
#
#   scripts/bench_ab.sh OLD_BINARY NEW_BINARY [WORKLOAD] [STEPS] [REPS]
#   e.g. git worktree add /tmp/old HEAD~1 && (cd /tmp/old && cargo build --release) &&
#        scripts/bench_ab.sh /tmp/old/target/release/arcdem target/release/arcdem oval10k 3000 3
#
# Both builds should use the same flags (since commit 541d251 the project builds for x86-64-v3 by
# its .cargo/config.toml; an older commit built that way is a fair baseline, a checkout from
# before it is not unless built with RUSTFLAGS="-C target-cpu=x86-64-v3").
#
# Prints one line per pair of runs: the two rates (M particle-steps/s), new/old, whether the
# two final states are the same bits (when both builds print `state_hash`), and each stage's
# time per step in µs, old/new (when both print `phase_seconds_per_step`). The two cores are not
# equal at any moment: a stage whose code did not change is the yardstick (e.g. the pair stage
# over place_arcs + integrate, docs/performance.md "Eighth round").
set -eu
old=$1; new=$2; wl=${3:-oval10k}; steps=${4:-2000}; reps=${5:-3}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
rate() { python3 -c 'import json,sys; print("%.3f" % (json.load(open(sys.argv[1]))["particle_steps_per_second"]/1e6))' "$1"; }
for r in $(seq "$reps"); do
  "$old" bench --workload "$wl" --threads 1 --steps "$steps" --warmup 300 --json > "$tmp/old.json" &
  "$new" bench --workload "$wl" --threads 1 --steps "$steps" --warmup 300 --json > "$tmp/new.json" &
  wait
  o=$(rate "$tmp/old.json"); n=$(rate "$tmp/new.json")
  # the final states' hashes, where both builds report one (arcdem ≥ 2026-12-20)
  bits=$(python3 -c 'import json,sys
h = [json.load(open(f)).get("state_hash") for f in sys.argv[1:]]
print("" if None in h else ("same bits" if h[0] == h[1] else "DIFFERENT BITS %s %s" % tuple(h)))' "$tmp/old.json" "$tmp/new.json")
  # the stage times of both (µs per step, old/new), where both builds report them (≥ 346d559)
  stages=$(python3 -c 'import json,sys
p = [json.load(open(f)).get("phase_seconds_per_step") for f in sys.argv[1:]]
print("" if None in p else "| " + " ".join("%s %.0f/%.0f" % (k, 1e6 * p[0][k], 1e6 * p[1][k]) for k in p[0] if k in p[1]))' "$tmp/old.json" "$tmp/new.json")
  echo "pair $r: old $o new $n new/old $(python3 -c "print('%.3f' % ($n / $o))") $bits $stages"
done
