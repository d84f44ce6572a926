#!/usr/bin/python3
"""Whether two calib sweep folders hold the same figures, to the bit.

Usage: compare_sweep_metrics.py BEFORE AFTER

Every metrics/*.json of BEFORE against the same file of AFTER: each member
(metrics, per_threshold, intervals, comparisons, detection, ...) compared as
parsed JSON, so a number equal in value is equal in bits (the files are
written with shortest round-trip decimals). Strings that name the folder
(an artefact's path, DIR/artefacts/...) are compared with DIR taken out. Exits 1
when any file is missing or any member differs, naming it.
"""
import json
import os
import re
import sys

ARTEFACT_PATH = re.compile(r"\S*/artefacts/")


def without_folder(value):
    if isinstance(value, str):
        return ARTEFACT_PATH.sub("<out>/artefacts/", value)
    if isinstance(value, list):
        return [without_folder(v) for v in value]
    if isinstance(value, dict):
        return {k: without_folder(v) for k, v in value.items()}
    return value


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    before, after = sys.argv[1], sys.argv[2]
    names = sorted(n for n in os.listdir(os.path.join(before, "metrics")) if n.endswith(".json"))
    differ, members, intervals = 0, 0, 0
    for name in names:
        other = os.path.join(after, "metrics", name)
        if not os.path.exists(other):
            print(f"{name}: missing in {after}")
            differ += 1
            continue
        with open(os.path.join(before, "metrics", name)) as f:
            a = without_folder(json.load(f))
        with open(other) as f:
            b = without_folder(json.load(f))
        for key in sorted(set(a) | set(b)):
            members += 1
            if key == "intervals":
                intervals += 1
            if a.get(key) != b.get(key):
                print(f"{name}: member {key} differs")
                differ += 1
    print(f"{len(names)} metrics files, {members} members ({intervals} with intervals): {differ} differ")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
