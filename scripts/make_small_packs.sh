#!/usr/bin/env bash
# Remake the two small packs shipped for `arcdem bench` (the 1k end of the size curve):
#   crates/arcdem/data/disc1k.txt     DISC10K's lowest tenth (1 000 discs, a free surface under
#                                     gravity), 300 000 steps (0.3 s) until still
#   crates/arcdem/data/oval1k.json.gz OVAL10K's lowest tenth (1 146 ovals, its servo walls at
#                                     200 kPa), 100 000 steps until its walls carry their targets
# Each run prints how still the pack is when saved (fastest particle, kinetic energy, what each
# servo wall carries); about 40 s and 60 s on one core. Rebuild arcdem afterwards (the packs are
# compiled in; the build before needs the old files in place, as a checkout has them) and run
# `cargo test --release -p arcdem the_shipped_small_packs_are_settled`. Made this way on
# 2026-12-21 (docs/performance.md, "Benchmark workloads").
set -eu
cd "$(dirname "$0")/.."
cargo build --release -p arcdem
bin=target/release/arcdem
"$bin" bench --workload disc1k-cut --threads 1 --warmup 0 --steps 300000 --save crates/arcdem/data/disc1k.txt
"$bin" bench --workload oval1k-cut --threads 1 --warmup 0 --steps 100000 --save crates/arcdem/data/oval1k.json.gz
