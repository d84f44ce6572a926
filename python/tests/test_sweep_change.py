"""scripts/sweep_change.py on two hand-made sweep folders: the largest change
of each headline figure and the objectives' lower/same/higher counts, worked
out by hand below."""
import json
import os
import subprocess
import sys

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "..", "scripts", "sweep_change.py")


def write(path, value):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        json.dump(value, f)


def metrics(dece, nll, mean_ap=None):
    out = {"metrics": {"dece": dece, "nll": nll}}
    if mean_ap is not None:
        out["detection"] = {"mean_ap": mean_ap}
    return out


def make_folders(tmp):
    a, b = os.path.join(tmp, "a"), os.path.join(tmp, "b")
    # dece: |5.25 - 5.0| = 0.25 on x, |2.5 - 3.0| = 0.5 on y (the largest);
    # nll unchanged; mean_ap 0.40 -> 0.41 on x only; z is in A alone.
    write(f"{a}/metrics/x__val-test.json", metrics(5.0, 0.5, 0.40))
    write(f"{b}/metrics/x__val-test.json", metrics(5.25, 0.5, 0.41))
    write(f"{a}/metrics/y__val-test.json", metrics(3.0, 0.7))
    write(f"{b}/metrics/y__val-test.json", metrics(2.5, 0.7))
    write(f"{a}/metrics/z__val-test.json", metrics(1.0, 0.1))
    # global: 1.0 -> 0.999 (lower, -1e-3 relative), 2.0 -> 2.0 (the same)
    write(f"{a}/artefacts/g.json", {"scope": "global", "fits": [
        {"threshold": 0.1, "fit": {"objective_value": 1.0}},
        {"threshold": 0.2, "fit": {"objective_value": 2.0}}]})
    write(f"{b}/artefacts/g.json", {"scope": "global", "fits": [
        {"threshold": 0.1, "fit": {"objective_value": 0.999}},
        {"threshold": 0.2, "fit": {"objective_value": 2.0}}]})
    # class-wise per output: car x 1.0 -> 1.1 (higher, +0.1), y the same;
    # bus fell back to the global set, so it is not a fit of its own.
    def classwise(x):
        return {"scope": "classwise", "fits": [{"threshold": 0.1, "fit": {"objective_value": 9.0}, "classes": {
            "car": {"fallback": None, "fit": {"outputs": {"x": x, "y": 1.0}}},
            "bus": {"fallback": "global", "fit": {"outputs": {"x": 5.0, "y": 5.0}}}}}]}
    write(f"{a}/artefacts/c.json", classwise(1.0))
    write(f"{b}/artefacts/c.json", classwise(1.1))
    return a, b


def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)


def row(output, first):
    return next(line.split() for line in output.splitlines() if line.split()[:1] == [first])


def test_largest_changes_and_objectives(tmp_path):
    a, b = make_folders(str(tmp_path))
    r = run(a, b, "--tolerance", "0.3")
    assert r.returncode == 0, r.stderr
    assert "of 2 metrics files in both" in r.stdout
    dece = row(r.stdout, "dece")
    assert float(dece[1]) == 0.5 and dece[2] == "1" and dece[3] == "y__val-test:"
    nll = row(r.stdout, "nll")
    assert float(nll[1]) == 0.0 and nll[2] == "0"
    mean_ap = row(r.stdout, "mean_ap")
    assert abs(float(mean_ap[1]) - 0.01) < 1e-12
    g = row(r.stdout, "g")
    assert g[1:5] == ["2", "1", "1", "0"] and abs(float(g[5]) + 1e-3) < 1e-9 and float(g[6]) == 0.0
    c = row(r.stdout, "c")
    assert c[1:5] == ["2", "0", "1", "1"] and float(c[5]) == 0.0 and abs(float(c[6]) - 0.1) < 1e-9
    assert row(r.stdout, "all")[1:5] == ["4", "1", "2", "1"]


def test_fail_above_and_bad_folders(tmp_path):
    a, b = make_folders(str(tmp_path))
    assert run(a, b, "--fail-above", "0.4").returncode == 1  # dece moved by 0.5
    assert run(a, b, "--fail-above", "0.6").returncode == 0
    missing = run(a, str(tmp_path / "none"))
    assert missing.returncode == 2 and "is not a folder" in missing.stderr
    with open(os.path.join(b, "metrics", "x__val-test.json"), "w", encoding="utf-8") as f:
        f.write("{not json")
    broken = run(a, b)
    assert broken.returncode == 3 and "x__val-test.json" in broken.stderr
