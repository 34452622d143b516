# Shared by scripts/size_curve.sh and scripts/thread_scaling.sh (sourced, not run): the release
# build, the results file ${OUT:-$default_out}/results.jsonl (its first line names the commit),
# REPS, and `rate WORKLOAD THREADS`, one timed `arcdem bench` run (its JSON line appended to the
# results) printed as M particle-steps/s. The caller sets `default_out` and `set -eu`.
cd "$(dirname "${BASH_SOURCE[0]}")/.."
reps=${REPS:-3}
out=${OUT:-$default_out}; mkdir -p "$out"; : > "$out/results.jsonl"
cargo build --release -q -p arcdem
bin=target/release/arcdem
echo "{\"commit\": \"$(git describe --always --dirty 2>/dev/null || echo unknown)\", \"date\": \"$(date -u +%FT%TZ)\"}" >> "$out/results.jsonl"
# workload steps warm-up (about 10 s each on one core of the 2026 host)
declare -A steps=([disc10k]=10000 [disc1k]=100000 [disc100k]=800 [disc1m]=80
                  [oval10k]=2000 [oval1k]=20000 [oval100k]=160 [oval1m]=16)
declare -A warm=([disc10k]=2000 [disc1k]=2000 [disc100k]=200 [disc1m]=10
                 [oval10k]=300 [oval1k]=300 [oval100k]=20 [oval1m]=3)
rate() { # workload threads -> M particle-steps/s
  if [[ -z "${steps[$1]:-}" ]]; then
    echo "$0: no run length for workload '$1' (known: ${!steps[*]})" >&2
    exit 2
  fi
  "$bin" bench --workload "$1" --threads "$2" --steps "${steps[$1]}" --warmup "${warm[$1]}" --json |
    tee -a "$out/results.jsonl" |
    python3 -c 'import json,sys; print("%.4f" % (json.load(sys.stdin)["particle_steps_per_second"] / 1e6))'
}
