#!/usr/bin/env python3
"""Replica groups of `arcdem compare --group` tables, and a straight line through all runs.

    scripts/group_line_fit.py TABLE.csv [TABLE.csv ...]

Each TABLE is the per-run CSV that `arcdem compare` writes beside its figure (columns `group`,
`peak_friction_angle_deg`, `smoothed_peak_friction_angle_deg`, `mean_friction_angle_deg`); a
group's name must end in its numeric value (e.g. `β=0.33`). A run folder listed in several
tables counts once. Prints, for the raw peak, the smoothed peak and the mean level: each
group's mean and sd of one run, each group's difference from the first group with its
standard error, the pooled sd of one run, and the least-squares line φ = c + k·x through every
run with the standard error of k from the residuals, and the line's shift from the first
group's value to each other's (docs/experiments/2026-12-20-time-step.md).
"""
import csv
import math
import re
import sys

runs = {}
for path in sys.argv[1:]:
    for r in csv.DictReader(open(path)):
        x = float(re.search(r'[-+0-9.eE]+$', r['group']).group(0))
        runs.setdefault(r['run_dir'], (x, r))
runs = list(runs.values())
first = runs[0][0] if runs else None
for key, name in [('peak_friction_angle_deg', 'raw peak'),
                  ('smoothed_peak_friction_angle_deg', 'smoothed peak'),
                  ('mean_friction_angle_deg', 'mean level')]:
    print(f'## {name} (degrees)')
    by = {}
    for x, r in runs:
        by.setdefault(x, []).append(float(r[key]))
    stats = {}
    for x in by:
        v = by[x]
        n = len(v)
        m = sum(v) / n
        sd = math.sqrt(sum((y - m) ** 2 for y in v) / (n - 1)) if n > 1 else float('nan')
        stats[x] = (n, m, sd)
        print(f'  {x}: {n} runs, mean {m:.3f}, sd {sd:.3f}')
    n0, m0, s0 = stats[first]
    for x in by:
        if x != first:
            n, m, sd = stats[x]
            print(f'  {x} - {first}: {m - m0:+.3f} ± {math.sqrt(s0 ** 2 / n0 + sd ** 2 / n):.3f}')
    ss = sum((y - stats[x][1]) ** 2 for x in by for y in by[x])
    dof = sum(len(v) - 1 for v in by.values())
    print(f'  pooled sd of one run: {math.sqrt(ss / dof):.3f} ({dof} degrees of freedom)')
    xs = [x for x, _ in runs]
    ys = [float(r[key]) for _, r in runs]
    if len(set(xs)) > 1 and len(xs) > 2:
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        sxx = sum((x - mx) ** 2 for x in xs)
        k = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
        c = my - k * mx
        s = math.sqrt(sum((y - c - k * x) ** 2 for x, y in zip(xs, ys)) / (len(xs) - 2))
        sk = s / math.sqrt(sxx)
        print(f'  line: phi = {c:.3f} {k:+.3f} x (k ± {sk:.3f}, {len(xs) - 2} degrees of freedom)')
        for x in by:
            if x != first:
                print(f'  line: shift {first} -> {x}: {k * (x - first):+.3f} ± {sk * abs(x - first):.3f}')
