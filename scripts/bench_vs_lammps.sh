#!/usr/bin/env bash
# Speed of arcdem beside LAMMPS, measured in one run on this machine (the machines are shared and
# noisy: quote ratios from one run of this script, never rates from different runs).
#   scripts/bench_vs_lammps.sh [OVAL_PACK.json]
# DISC10K: LAMMPS (../shared/bench/lammps.sh, Debian package) and arcdem on 1 and 2 cores.
# OVAL10K: arcdem only, on a saved dense oval pack (default: the shipped
# crates/arcdem/data/oval10k.json.gz), with OVAL_STEPS (default 20000) timed steps after
# OVAL_WARMUP (default 2000).
set -eu
cd "$(dirname "$0")/.."
cargo build --release -q -p arcdem
bin=target/release/arcdem
lammps=../shared/bench/lammps.sh
for n in 1 2; do
  if [ -x "$lammps" ]; then
    l=$("$lammps" disc10k "$n" 2>/dev/null | tail -n 1)
  else
    l=""
  fi
  a=$("$bin" bench --workload disc10k --threads "$n" --json)
  python3 - "$n" "$l" "$a" <<'PY'
import json, sys
n, l, a = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
r = a["particle_steps_per_second"]
if l:
    print(f"DISC10K {n} core(s): LAMMPS {float(l)/1e6:.2f} M/s, arcdem {r/1e6:.2f} M/s, ratio {r/float(l):.2f}, contacts/particle {a['contacts_per_particle']:.2f}")
else:
    print(f"DISC10K {n} core(s): arcdem {r/1e6:.2f} M/s (no LAMMPS), contacts/particle {a['contacts_per_particle']:.2f}")
PY
done
from=()
[ $# -ge 1 ] && from=(--from "$1")
for n in 1 2; do
  "$bin" bench --workload oval10k "${from[@]}" --threads "$n" \
    --steps "${OVAL_STEPS:-20000}" --warmup "${OVAL_WARMUP:-2000}" --json
done
