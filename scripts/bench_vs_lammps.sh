#!/usr/bin/env bash
# Speed of arcdem beside LAMMPS, measured in one run on this machine (machines are shared and
# noisy: quote ratios from one run of this script, never rates from different runs).
#
#   scripts/bench_vs_lammps.sh            DISC10K (LAMMPS and arcdem) and OVAL10K, 1 and 2 cores
#   SIZES=1 scripts/bench_vs_lammps.sh    also the size curve: disc1k, disc100k, disc1m, oval1k, oval100k, oval1m
#
# Everything it needs is in the repository: LAMMPS runs scripts/lammps/in.disc10k on the discs of
# crates/arcdem/data/disc10k.txt (converted by scripts/lammps/disc10k_data.py). LAMMPS comes from
# the Debian packages (`lammps`, and `openmpi-bin` for 2 ranks); the script installs them with
# apt-get when they are missing and it runs as root, and otherwise leaves LAMMPS out.
# Knobs: STEPS (20000) and WARM (2000) for DISC10K, OVAL_STEPS (4000) and OVAL_WARM (500).
# Prints a Markdown table; the raw results go to ${OUT:-target/bench}/results.jsonl.
set -eu
cd "$(dirname "$0")/.."
steps=${STEPS:-20000}; warm=${WARM:-2000}
osteps=${OVAL_STEPS:-4000}; owarm=${OVAL_WARM:-500}
out=${OUT:-target/bench}; mkdir -p "$out"; : > "$out/results.jsonl"
cargo build --release -q -p arcdem
bin=target/release/arcdem

have_lammps() { command -v lmp >/dev/null 2>&1 && command -v mpirun >/dev/null 2>&1; }
if ! have_lammps && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing LAMMPS from the Debian packages ..." >&2
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq lammps openmpi-bin) >&2 || true
fi

lammps() { # cores -> particle-steps/s (LAMMPS's own loop time of the timed run)
  local n=$1 log
  log=$(mktemp)
  python3 scripts/lammps/disc10k_data.py crates/arcdem/data/disc10k.txt "$out/disc10k.data"
  local pre=()
  [ "$n" = 1 ] || pre=(mpirun --allow-run-as-root --oversubscribe --bind-to none -np "$n")
  "${pre[@]}" lmp -in scripts/lammps/in.disc10k -var data "$out/disc10k.data" \
      -var steps "$steps" -var warm "$warm" -log none -screen "$log" >/dev/null
  local loop atoms z
  loop=$(grep "^Loop time" "$log" | tail -n 1 | awk '{print $4}')
  atoms=$(grep "^ARCDEM-LAMMPS" "$log" | awk '{print $3}')
  z=$(grep "^ARCDEM-LAMMPS" "$log" | awk '{print $7}')
  rm -f "$log"
  python3 -c "import json; print(json.dumps({'code':'lammps','workload':'disc10k','threads':$n,'particles':$atoms,'steps':$steps,'particle_steps_per_second':$atoms*$steps/$loop,'contacts_per_particle':$z}))"
}

arcdem() { # workload threads steps warm
  "$bin" bench --workload "$1" --threads "$2" --steps "$3" --warmup "$4" --json |
    python3 -c "import json,sys; d=json.load(sys.stdin); d['code']='arcdem'; print(json.dumps(d))"
}

for n in 1 2; do
  if have_lammps; then lammps "$n" >> "$out/results.jsonl"; fi
  arcdem disc10k "$n" "$steps" "$warm" >> "$out/results.jsonl"
done
for n in 1 2; do arcdem oval10k "$n" "$osteps" "$owarm" >> "$out/results.jsonl"; done
if [ "${SIZES:-0}" = 1 ]; then
  # the same work per run: steps inversely proportional to the particle count
  # (disc1k, oval1k: the shipped settled packs, warmed up like their bases)
  arcdem disc1k 1 $((steps * 10)) "$warm" >> "$out/results.jsonl"
  arcdem oval1k 1 $((osteps * 10)) "$owarm" >> "$out/results.jsonl"
  arcdem disc100k 1 $((steps / 10)) 200 >> "$out/results.jsonl"
  arcdem disc1m 1 $((steps / 100)) 20 >> "$out/results.jsonl"
  arcdem oval100k 1 $((osteps / 10)) 50 >> "$out/results.jsonl"
  arcdem oval1m 1 $((osteps / 100)) 5 >> "$out/results.jsonl"
fi

python3 - "$out/results.jsonl" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
def get(code, wl, n):
    for r in rows:
        if r["code"] == code and r["workload"] == wl and r["threads"] == n:
            return r
print("| workload | particles | threads | arcdem (M particle-steps/s) | LAMMPS DISC10K (M/s) | arcdem / LAMMPS | arcdem 2 threads / 1 | per core / its 10k base's | contacts per particle | memory (B/particle) |")
print("|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    if r["code"] != "arcdem":
        continue
    n, wl = r["threads"], r["workload"]
    l = get("lammps", "disc10k", n)
    one = get("arcdem", wl, 1)
    rate = r["particle_steps_per_second"]
    lm = f"{l['particle_steps_per_second']/1e6:.2f}" if l else "—"
    ratio = f"{rate/l['particle_steps_per_second']:.2f}×" if l else "—"
    scale = f"{rate/one['particle_steps_per_second']:.2f}×" if n > 1 and one else ""
    # the size curve: the rate per core against its family's 10k base on one thread
    base = get("arcdem", wl[:4] + "10k", 1)
    size = f"{rate/base['particle_steps_per_second']:.2f}" if n == 1 and base else ""
    mem = r.get("peak_memory_bytes_per_particle")
    mem = f"{mem:.0f}" if mem else "—"
    print(f"| {wl} | {r['particles']} | {n} | {rate/1e6:.2f} | {lm} | {ratio} | {scale} | {size} | {r['contacts_per_particle']:.2f} | {mem} |")
PY
