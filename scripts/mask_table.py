#!/usr/bin/env python3
"""Print the by-wall and by-mask table of finished arcdem run folders (Markdown).

Usage: scripts/mask_table.py [--late 0.08 0.15] RUN_DIR [RUN_DIR ...]

For each run folder (summary.json, history.csv, masks.csv as `arcdem run` writes them,
docs/outputs.md): the smoothed peak friction angle by wall and by the preset masks (summary.json's
`peak_friction_angle_wall_smoothed_deg` and `masks.<name>.peak_friction_angle_smoothed_deg`),
the mean stress ratio sigma1/sigma3 over a late strain window (default 8-15 % of axial strain)
by wall and by the preset masks whole, up, mid and bottom (other masks are not shown), `mask_mid_over_ends`, `mask_nonuniformity` (on q), `mask_mid_over_ends_ratio` and
`mask_nonuniformity_ratio` (on sigma1/sigma3; recomputed from masks.csv for run folders written
before these keys existed), the final volumetric strain
and the shear band. Standard library only.
"""
import csv
import json
import math
import sys
from pathlib import Path


def late_means(run, lo, hi):
    out = {}
    with open(run / "history.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if lo <= float(r["axial_strain"]) <= hi]
    if rows:
        out["wall"] = (sum(float(r["stress_ratio_wall"]) for r in rows) / len(rows), len(rows))
    path = run / "masks.csv"
    if path.exists():
        acc = {}
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                e = float(r["axial_strain"])
                if lo <= e <= hi and r["valid"].strip().lower() == "true":
                    s, n = acc.get(r["mask"], (0.0, 0))
                    acc[r["mask"]] = (s + float(r["stress_ratio"]), n + 1)
        for m, (s, n) in acc.items():
            out[m] = (s / n, n)
    return out


def ratio_measures(run):
    """(non-uniformity, mid over ends) on sigma1/sigma3 between up, mid and bottom, as
    summary.json's `mask_nonuniformity_ratio` and `mask_mid_over_ends_ratio` (docs/outputs.md)."""
    path = run / "masks.csv"
    if not path.exists():
        return None, None
    at = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            if r["mask"] in ("up", "mid", "bottom") and float(r["axial_strain"]) >= 0.005:
                at.setdefault(r["axial_strain"], {})[r["mask"]] = float(r["stress_ratio"])
    a = c = n = 0
    for m in at.values():
        if len(m) == 3 and all(math.isfinite(v) for v in m.values()):
            u, mi, b = m["up"], m["mid"], m["bottom"]
            a += (max(u, mi, b) - min(u, mi, b)) / ((u + mi + b) / 3)
            c += mi / (0.5 * (u + b))
            n += 1
    return (a / n, c / n) if n else (None, None)


def fmt(x, digits=2):
    return "—" if x is None else f"{x:.{digits}f}"


def main(argv):
    lo, hi = 0.08, 0.15
    runs = []
    it = iter(argv)
    for a in it:
        if a == "--late":
            try:
                lo, hi = float(next(it)), float(next(it))
            except (StopIteration, ValueError):
                sys.exit("--late needs two strains, e.g. --late 0.08 0.15")
        else:
            runs.append(a)
    if not runs:
        sys.exit(__doc__)
    names = ["whole", "up", "mid", "bottom"]
    cols = (["run", "boundary", "δ (°)", "by wall φp (°)"]
            + [f"{m} φp (°)" for m in names]
            + ["late R wall"] + [f"late R {m}" for m in names]
            + ["records in window", "mid/ends (q)", "non-uniformity (q)", "mid/ends (R)",
               "non-uniformity (R)", "εv end", "band"])
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    short = []
    for a in runs:
        run = Path(a)
        s = json.loads((run / "summary.json").read_text())
        late = late_means(run, lo, hi)
        masks = s.get("masks") or {}
        peaks = [fmt((masks.get(m) or {}).get("peak_friction_angle_smoothed_deg")) for m in names]
        lates = [fmt(late.get(m, (None, 0))[0], 3) for m in ["wall"] + names]
        n_window = late.get("wall", (None, 0))[1]
        with open(run / "history.csv", newline="") as f:
            reached = max((float(r["axial_strain"]) for r in csv.DictReader(f)), default=0.0)
        if reached < hi - 0.005:
            short.append(f"{run.name} reached {100 * reached:.1f} %")
        band = s.get("shear_band")
        if band:
            second = band.get("second_angle_deg")
            btxt = f'{band["kind"]} {band["angle_deg"]:.0f}°' + (
                f"/{second:.0f}°" if second is not None else "") + f' ({band["contrast"]:.2f})'
        else:
            btxt = "none"
        ev = s.get("final_volumetric_strain")
        nu_r, me_r = s.get("mask_nonuniformity_ratio"), s.get("mask_mid_over_ends_ratio")
        if nu_r is None and me_r is None:
            nu_r, me_r = ratio_measures(run)
        print(f"| {run.name} | {s['boundary']} | {s['tilt_angle_deg']:.0f} | "
              f"{fmt(s.get('peak_friction_angle_wall_smoothed_deg'))} | " + " | ".join(peaks)
              + " | " + " | ".join(lates) + f" | {n_window}"
              + f" | {fmt(s.get('mask_mid_over_ends'))} | {fmt(s.get('mask_nonuniformity'))}"
              + f" | {fmt(me_r)} | {fmt(nu_r, 3)}"
              + f" | {fmt(None if ev is None else 100 * ev)} % | {btxt} |")
    print(f"\nlate R: the mean σ1/σ3 over {100 * lo:.0f}–{100 * hi:.0f} % of axial strain "
          "(by mask: the records where the mask is valid); φp: smoothed peaks (summary.json)")
    for line in short:
        print(f"warning: {line}, short of the late window's end")


if __name__ == "__main__":
    main(sys.argv[1:])
