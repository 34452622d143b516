#!/usr/bin/env python3
"""Write DISC10K as a LAMMPS data file (atom_style sphere) from arcdem's copy of the pack.

    disc10k_data.py crates/arcdem/data/disc10k.txt OUT.data

Input columns: id x y diameter vx vy (SI). LAMMPS's sphere style takes a density and gives
each disc the mass of a sphere of that diameter, as arcdem's bench does.
"""
import sys

src, out = sys.argv[1], sys.argv[2]
rows = []
with open(src) as f:
    for line in f:
        if line.startswith("#") or not line.strip():
            continue
        i, x, y, d, vx, vy = line.split()
        rows.append((int(i), float(x), float(y), float(d), float(vx), float(vy)))
with open(out, "w") as f:
    f.write("DISC10K from arcdem (crates/arcdem/data/disc10k.txt)\n\n")
    f.write(f"{len(rows)} atoms\n1 atom types\n\n")
    f.write("0.0 0.12 xlo xhi\n0.0 0.24 ylo yhi\n-0.0005 0.0005 zlo zhi\n\nAtoms # sphere\n\n")
    for k, (_, x, y, d, _, _) in enumerate(rows, 1):
        f.write(f"{k} 1 {d!r} 7800.0 {x!r} {y!r} 0.0\n")
    f.write("\nVelocities\n\n")
    for k, (_, _, _, _, vx, vy) in enumerate(rows, 1):
        f.write(f"{k} {vx!r} {vy!r} 0.0 0.0 0.0 0.0\n")
