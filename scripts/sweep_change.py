#!/usr/bin/python3
"""What changed between two `calib sweep` result folders (issue 30: a faster
route may move a figure only within the optimiser's tolerance, and where it
finds a lower objective the tables say so).

Two reports, both from the folders' own files:

- Headline figures: for every metrics file present in both folders (same
  name: artefact id and split), every threshold-mean figure of `metrics`
  (dece, laece, laace, nll, brier, mca_xyz, mca_lwh, mca_yaw, ks_xyz) and
  the detection figures (mean_ap, nd_score), the largest absolute change
  |B - A|, where it happened, and on how many files it is above --tolerance.
- Fit objectives: for every artefact present in both, every fit it records
  (each threshold; the global fit, or each class's fit that did not fall
  back; regression fits per output), B's training objective against A's:
  lower, the same within --relative, or higher, with the largest relative
  difference each way, by artefact.

Usage: scripts/sweep_change.py A_DIR B_DIR [--tolerance T] [--relative R]
       [--fail-above T]
--fail-above T exits 1 when some headline figure moved by more than T (for
scripts); otherwise the exit status is 0 when both folders could be read,
2 on a usage error and 3 when a file is not a sweep output.
"""
import argparse
import json
import math
import os
import sys

HEADLINE = ("dece", "laece", "laace", "nll", "brier", "mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz")
DETECTION = ("mean_ap", "nd_score")


def load(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        fail(3, f"cannot read {path}: {e} (is it a calib sweep output?)")


def fail(status, message):
    print(f"sweep_change: {message}", file=sys.stderr)
    sys.exit(status)


def json_files(folder, sub):
    d = os.path.join(folder, sub)
    if not os.path.isdir(d):
        fail(2, f"{d} is not a folder: give two calib sweep --out folders")
    return {n for n in os.listdir(d) if n.endswith(".json")}


def figures(metrics_file):
    """The headline figures of one metrics file, name -> value (None if absent)."""
    out = {k: metrics_file.get("metrics", {}).get(k) for k in HEADLINE}
    detection = metrics_file.get("detection") or {}
    for k in DETECTION:
        out[k] = detection.get(k)
    return out


def figure_changes(a_dir, b_dir, tolerance):
    names = sorted(json_files(a_dir, "metrics") & json_files(b_dir, "metrics"))
    largest = {k: (0.0, None, None, None) for k in HEADLINE + DETECTION}
    above = {k: 0 for k in largest}
    presence = {k: 0 for k in largest}  # files where A and B disagree on the figure being there
    for name in names:
        fa = figures(load(os.path.join(a_dir, "metrics", name)))
        fb = figures(load(os.path.join(b_dir, "metrics", name)))
        for k in largest:
            va, vb = fa[k], fb[k]
            if va is None or vb is None:
                presence[k] += (va is None) != (vb is None)
                continue
            change = abs(vb - va)
            if change > largest[k][0] or largest[k][1] is None:
                largest[k] = (change, name, va, vb)
            above[k] += change > tolerance
    return names, largest, above, presence


def leaf_objectives(artefact):
    """(key, objective) of every fit an artefact records: per threshold, the
    global fit or each class's own fit, per output where there are outputs."""
    out = []
    for fit in artefact.get("fits", []):
        t = fit.get("threshold")
        records = []
        if artefact.get("scope") == "classwise":
            for name, c in sorted(fit.get("classes", {}).items()):
                if c.get("fallback") is None and "fit" in c:
                    records.append((name, c["fit"]))
        else:
            records.append(("global", fit.get("fit", {})))
        for who, record in records:
            if isinstance(record.get("outputs"), dict):
                for output, value in sorted(record["outputs"].items()):
                    out.append(((t, who, output), value))
            elif record.get("objective_value") is not None:
                out.append(((t, who, ""), record["objective_value"]))
    return out


def objective_changes(a_dir, b_dir, relative):
    rows = []
    for name in sorted(json_files(a_dir, "artefacts") & json_files(b_dir, "artefacts")):
        a = dict(leaf_objectives(load(os.path.join(a_dir, "artefacts", name))))
        b = dict(leaf_objectives(load(os.path.join(b_dir, "artefacts", name))))
        lower = same = higher = 0
        most_lower = most_higher = 0.0
        for key in a.keys() & b.keys():
            va, vb = a[key], b[key]
            d = (vb - va) / max(abs(va), 1e-300)
            if not math.isfinite(d):
                continue
            if d < -relative:
                lower += 1
                most_lower = min(most_lower, d)
            elif d > relative:
                higher += 1
                most_higher = max(most_higher, d)
            else:
                same += 1
        rows.append((name[:-5], len(a.keys() & b.keys()), lower, same, higher, most_lower, most_higher))
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("a_dir")
    p.add_argument("b_dir")
    p.add_argument("--tolerance", type=float, default=0.0, help="a figure's change counted above this (default 0)")
    p.add_argument("--relative", type=float, default=1e-9, help="objectives the same within this relative (1e-9)")
    p.add_argument("--fail-above", type=float, default=None)
    args = p.parse_args()
    names, largest, above, presence = figure_changes(args.a_dir, args.b_dir, args.tolerance)
    print(f"headline figures of {len(names)} metrics files in both ({args.a_dir} -> {args.b_dir}):")
    print(f"{'figure':9} {'largest |B - A|':>16} {'files above ' + format(args.tolerance, 'g'):>16}  where (A -> B)")
    worst = 0.0
    for k, (change, name, va, vb) in largest.items():
        where = f"{name[:-5]}: {va:.6g} -> {vb:.6g}" if change > 0 else "-"
        if presence[k]:
            where += f"; present in one folder only in {presence[k]} files"
        print(f"{k:9} {change:16.3e} {above[k]:16d}  {where}")
        worst = max(worst, change)
    rows = objective_changes(args.a_dir, args.b_dir, args.relative)
    print(f"\ntraining objectives, B against A (the same within {args.relative:g} relative):")
    print(f"{'artefact':32} {'fits':>6} {'lower':>6} {'same':>6} {'higher':>6} {'most lower':>11} {'most higher':>11}")
    totals = [0, 0, 0, 0]
    for name, n, lower, same, higher, ml, mh in rows:
        print(f"{name:32} {n:6d} {lower:6d} {same:6d} {higher:6d} {ml:11.2e} {mh:11.2e}")
        for i, v in enumerate((n, lower, same, higher)):
            totals[i] += v
    print(f"{'all':32} {totals[0]:6d} {totals[1]:6d} {totals[2]:6d} {totals[3]:6d}")
    if args.fail_above is not None and worst > args.fail_above:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
