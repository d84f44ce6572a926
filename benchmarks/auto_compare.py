#!/usr/bin/python3
"""calib's default fitter (auto) side by side with scipy and with calib's
own DE, in one run (docs/benchmarks.md, "Issue 30").

Confidence calibrators (TS, PS, DA-TS, DA-PS, Beta x global, class-wise over
the threshold grid; NLL, gamma 0.2): for every fit, auto's objective against
calib's DE + polish (scipy's defaults, seed 1), scipy's
differential_evolution (defaults, seed 1) and scipy's minimize(L-BFGS-B)
with analytic gradients from the identity and from the naive optimum (the
density gains held at 0, then freed), the best of the two; then the time of
calib's whole processes (`calib fit`, reading the file and writing the
artefact; median of --runs) against scipy's fit time alone.

Variance calibrators (TS, DA-TS x global, class-wise; MCA, gamma 0.3, the
seven outputs): auto's MCA against calib's DE and scipy's
differential_evolution (defaults without polish, seed 1: the MCA is
piecewise constant), and the times likewise.

With --in-process DIR (the directory holding the built `calib` Python
package, e.g. build/python), calib's fits are also timed inside this Python
process: `calib.fit` on the detections read once beforehand, on the same
footing as scipy (arrays in memory, no process, no file read or hash); its
objectives must equal the `calib fit` process's artefact to the bit.

A confidence fit passes when auto <= calib DE (1 + 1e-9), <= scipy DE
(1 + 1e-9) and <= L-BFGS-B (1 + 1e-7); a variance fit when auto <= calib's
DE at the same seed + 1e-9 (the fits above scipy's DE, whose random numbers
differ, are counted beside). The targets of issue 30:
auto at least 30x faster than scipy's DE and 3x faster than L-BFGS-B
(confidence), 20x faster than scipy's DE (MCA).

Usage: benchmarks/auto_compare.py CALIB_BINARY VAL.h5 [--task cls|reg|both]
       [--thresholds A:B:S] [--calib-fraction F] [--runs R] [--configs TS:global,...]
Needs Debian's python3-numpy, -scipy and -h5py (for comparison only).
"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import differential_evolution, minimize
from scipy.special import expit

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare_data as cd  # noqa: E402

CLS_GAMMA, REG_GAMMA = 0.2, 0.3
CLIP = 1e-6


def phi(x, gamma):
    return 1.0 + gamma * np.tanh(x)


def dphi(x, gamma):
    return gamma * (1.0 - np.tanh(x) ** 2)


def beta_features(l):
    """ln p and -ln(1 - p) of the clipped p = sigmoid(l)."""
    p = np.clip(expit(l), CLIP, 1.0 - CLIP)
    return np.log(p), -np.log1p(-p)


# Each confidence map: its logit and gradient rows, bounds, identity and the
# indices of its density gains (calib's maps.hpp and traits).
def ts(p, l, z, g):
    return l / p[0], [-l / p[0] ** 2]


def ps(p, l, z, g):
    return p[0] * l + p[1], [l, np.ones_like(l)]


def dats(p, l, z, g):
    f = phi(p[1] * z, g)
    return l / (p[0] * f), [-l / (p[0] ** 2 * f), -l / (p[0] * f * f) * dphi(p[1] * z, g) * z]


def daps(p, l, z, g):
    fa, fb = phi(p[2] * z, g), phi(p[3] * z, g)
    return (p[0] * l * fa + p[1] * fb,
            [l * fa, fb, p[0] * l * dphi(p[2] * z, g) * z, p[1] * dphi(p[3] * z, g) * z])


def beta(p, l, z, g):
    lp, lq = beta_features(l)  # a ln p - b ln(1 - p) + c
    return p[0] * lp + p[1] * lq + p[2], [lp, lq, np.ones_like(l)]


MAPS = {
    "TS": (ts, [(0.05, 20.0)], [1.0], []),
    "PS": (ps, [(0.01, 10.0), (-10.0, 10.0)], [1.0, 0.0], []),
    "DA-TS": (dats, [(0.05, 20.0), (-10.0, 10.0)], [1.0, 0.0], [1]),
    "DA-PS": (daps, [(0.01, 10.0), (-10.0, 10.0), (-10.0, 10.0), (-10.0, 10.0)], [1.0, 0.0, 0.0, 0.0], [2, 3]),
    "Beta": (beta, [(0.0, 20.0), (0.0, 20.0), (-20.0, 20.0)], [1.0, 1.0, 0.0], []),
}


def nll_and_gradient(method, l, y, z):
    mapping = MAPS[method][0]

    def f(p):
        m, dm = mapping(p, l, z, CLS_GAMMA)
        value = float(np.mean(np.logaddexp(0.0, m) - y * m))
        return value, np.array([np.dot(d, expit(m) - y) for d in dm]) / len(y)
    return f


def lbfgsb(f, x0, bounds):
    r = minimize(f, np.array(x0, float), jac=True, method="L-BFGS-B", bounds=bounds)
    return float(r.fun), r.x


def scipy_confidence_fits(method, l, y, z):
    """(DE value, DE seconds, L-BFGS-B best of identity and naive, seconds,
    L-BFGS-B CPU seconds)."""
    _, bounds, identity, gains = MAPS[method]
    f = nll_and_gradient(method, l, y, z)
    t0 = time.perf_counter()
    de = differential_evolution(lambda p: f(p)[0], bounds, seed=1)
    t1 = time.perf_counter()
    cpu1 = time.process_time()
    best, _ = lbfgsb(f, identity, bounds)
    if gains:
        free = [j for j in range(len(bounds)) if j not in gains]

        def held(q):
            p = np.array(identity, float)
            p[free] = q
            v, g = f(p)
            return v, g[free]
        _, q = lbfgsb(held, [identity[j] for j in free], [bounds[j] for j in free])
        start = np.array(identity, float)
        start[free] = q
        best = min(best, lbfgsb(f, start, bounds)[0])
    return float(de.fun), t1 - t0, best, time.perf_counter() - t1, time.process_time() - cpu1


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_calib(args, calib_args, out, runs, cpu=None):
    """Median wall seconds of `runs` calib processes, and the artefact; the
    median CPU seconds (user + system, every thread) appended to `cpu`."""
    times, cpus = [], []
    for _ in range(runs):
        c0, t0 = children_cpu(), time.perf_counter()
        subprocess.run([args.calib] + calib_args + ["--out", out, "--quiet"], check=True)
        times.append(time.perf_counter() - t0)
        cpus.append(children_cpu() - c0)
    if cpu is not None:
        cpu.append(statistics.median(cpus))
    with open(out) as f:
        return statistics.median(times), json.load(f)


def in_process_fit(args, calib_args, runs):
    """Median wall and CPU seconds of `runs` calib.fit calls in this process
    with the settings of `calib_args` (the `calib fit` flags), and the
    artefact's document."""
    import calib  # noqa: E402 (from --in-process)
    settings, k = {}, 0
    flags = calib_args[1:]
    while k < len(flags):
        name, value = flags[k][2:].replace("-", "_"), flags[k + 1]
        k += 2
        if name == "data":
            continue
        settings[name] = float(value) if name in ("gamma", "calib_fraction") else (
            int(value) if name in ("seed", "min_class_samples") else value)
    walls, cpus = [], []
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        artefact = calib.fit(args.in_process_detections, **settings)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus), artefact.to_dict()


def record_values(artefact, scope, key):
    """{(threshold index, class or -1): value} of each fit's record."""
    out = {}
    for k, fit in enumerate(artefact["fits"]):
        if scope == "global":
            out[(k, -1)] = key(fit["fit"])
            continue
        for cls, name in enumerate(artefact["class_names"]):
            c = fit["classes"].get(name)
            if c and not c.get("fallback") and c.get("fit"):
                out[(k, cls)] = key(c["fit"])
    return out


def groups(scope, labels, n_classes, min_samples):
    """(class or -1, row mask) of the fits one threshold runs."""
    yield -1, np.ones(len(labels), bool)
    if scope == "classwise":
        for cls in range(n_classes):
            m = labels == cls
            if m.sum() >= min_samples:
                yield cls, m


def compare_confidence(args, det, n_classes, part, thresholds, tmp):
    print(f"\nconfidence calibrators: NLL, gamma {CLS_GAMMA}, {len(thresholds)} thresholds {args.thresholds}")
    print(f"{'configuration':<17} {'scipy DE s':>10} {'L-BFGS-B s':>10} {'auto s':>8} {'vs DE':>7} "
          f"{'vs LBFGSB':>9} {'max vs calib DE':>15} {'vs scipy DE':>11} {'vs LBFGSB':>10} {'fails':>6}")
    totals = [0.0, 0.0, 0.0]
    cpu_totals = [0.0, 0.0]  # L-BFGS-B's fit CPU, calib's processes' CPU
    in_process_totals, in_process_rows = [0.0, 0.0], []
    fails_all = 0
    for method, scope in (c.split(":") for c in args.configs.split(",")):
        if method not in MAPS:
            continue
        scipy_de, scipy_lbfgsb, de_s, lb_s, lb_cpu = {}, {}, 0.0, 0.0, 0.0
        for k, t in enumerate(thresholds):
            keep = part & (expit(det["logit"]) >= t)
            l, y, c = det["logit"][keep], det["matched"][keep].astype(float), det["label"][keep]
            z = cd.standardise(det["density"][keep], c, n_classes)
            for cls, m in groups(scope, c, n_classes, args.min_class_samples):
                if scope == "classwise" and cls < 0:
                    continue
                a, ta, b, tb, cb = scipy_confidence_fits(method, l[m], y[m], z[m])
                scipy_de[(k, cls)], scipy_lbfgsb[(k, cls)] = a, b
                de_s += ta
                lb_s += tb
                lb_cpu += cb
        common = ["fit", "--data", args.data, "--task", "cls", "--method", method, "--scope", scope,
                  "--thresholds", args.thresholds, "--calib-fraction", str(args.calib_fraction)]
        if scope == "classwise":
            common += ["--min-class-samples", str(args.min_class_samples)]
        if method.startswith("DA-"):
            common += ["--gamma", str(CLS_GAMMA)]
        _, de = run_calib(args, common + ["--fitter", "de", "--seed", "1"], f"{tmp}/de.json", 1)
        auto_cpu = []
        auto_s, auto = run_calib(args, common, f"{tmp}/auto.json", args.runs, auto_cpu)
        cpu_totals = [cpu_totals[0] + lb_cpu, cpu_totals[1] + auto_cpu[0]]
        value = lambda r: r["objective_value"]  # noqa: E731
        if args.in_process:
            ip_s, ip_cpu, ip = in_process_fit(args, common, args.runs)
            same = record_values(ip, scope, value) == record_values(auto, scope, value)
            in_process_totals[0] += ip_s
            in_process_totals[1] += ip_cpu
            in_process_rows.append(f"{method + ' ' + scope:<17} in process: calib.fit {ip_s:.4f} s wall, "
                                   f"{ip_cpu:.4f} s CPU; L-BFGS-B {lb_s:.3f} s: {lb_s / ip_s:.1f}x by wall; "
                                   f"objectives {'equal to the process' if same else 'DIFFERENT from the process'}")
        av, dv = record_values(auto, scope, value), record_values(de, scope, value)
        rel = lambda a, b: (a - b) / abs(b)  # noqa: E731
        vs_de = max(rel(av[key], dv[key]) for key in av)
        vs_scipy = max(rel(av[key], scipy_de[key]) for key in av)
        vs_lb = max(rel(av[key], scipy_lbfgsb[key]) for key in av)
        fails = sum(rel(av[key], dv[key]) > 1e-9 or rel(av[key], scipy_de[key]) > 1e-9 or
                    rel(av[key], scipy_lbfgsb[key]) > 1e-7 for key in av)
        fails_all += fails
        totals = [totals[0] + de_s, totals[1] + lb_s, totals[2] + auto_s]
        print(f"{method + ' ' + scope:<17} {de_s:>10.2f} {lb_s:>10.2f} {auto_s:>8.3f} {de_s / auto_s:>6.1f}x "
              f"{lb_s / auto_s:>8.1f}x {vs_de:>+15.1e} {vs_scipy:>+11.1e} {vs_lb:>+10.1e} {fails:>3}/{len(av)}"
              f"   CPU: L-BFGS-B {lb_cpu:.2f} s, auto {auto_cpu[0]:.3f} s, {lb_cpu / auto_cpu[0]:.1f}x")
    print(f"{'all':<17} {totals[0]:>10.2f} {totals[1]:>10.2f} {totals[2]:>8.3f} {totals[0] / totals[2]:>6.1f}x "
          f"{totals[1] / totals[2]:>8.1f}x   (targets 30x, 3x; fits failing: {fails_all})")
    # On a shared machine a short process waits for a core longer than it
    # computes; the CPU seconds (calib's every thread, user + system; the
    # Python process's own for L-BFGS-B) are the figure that load leaves alone.
    print(f"{'all, CPU seconds':<17} L-BFGS-B {cpu_totals[0]:.2f} s, calib auto processes {cpu_totals[1]:.3f} s: "
          f"{cpu_totals[0] / cpu_totals[1]:.1f}x (load now {os.getloadavg()[0]:.1f})")
    if args.in_process:
        print("\n".join(in_process_rows))
        print(f"{'all, in process':<17} calib.fit {in_process_totals[0]:.3f} s wall, {in_process_totals[1]:.3f} s CPU; "
              f"L-BFGS-B {totals[1]:.2f} s wall: {totals[1] / in_process_totals[0]:.1f}x by wall; "
              f"by CPU {cpu_totals[0] / in_process_totals[1]:.1f}x")


def variance_slices(det, n_classes, part, t, scope, min_samples):
    """(class or -1, output k, v, residual, z, yaw) of the fits at threshold t."""
    selected = np.flatnonzero(part & (expit(det["logit"]) >= t))
    z_all = cd.standardise(det["density"][selected], det["label"][selected], n_classes)
    tp = det["matched"][selected]
    rows, z, labels = selected[tp], z_all[tp], det["label"][selected][tp]
    for cls, m in groups(scope, labels, n_classes, min_samples):
        if scope == "classwise" and cls < 0:
            continue
        for k in range(7):
            r = det["gt"][rows[m], k] - det["mean"][rows[m], k]
            yield cls, k, det["var"][rows[m], k], cd.wrap(r) if k == 6 else r, z[m], k == 6


def scipy_mca_fit(method, v, r, z, yaw):
    abs_r = np.abs(r)
    if method == "TS":
        bounds = [(0.01, 100.0)]
        output = lambda p: v / p[0]  # noqa: E731
    else:
        v_med = np.partition(v, len(v) // 2)[len(v) // 2]  # calib's upper median
        bounds = [(0.01, 100.0), (0.0, 10.0 * v_med), (-10.0, 10.0)]
        output = lambda p: (p[0] * v + p[1]) * phi(p[2] * z, REG_GAMMA)  # noqa: E731

    def objective(p):
        w = np.maximum(output(p), 1e-12)
        return cd.mca(abs_r * np.sqrt(w) if yaw else abs_r / np.sqrt(w))
    t0, c0 = time.perf_counter(), time.process_time()
    res = differential_evolution(objective, bounds, seed=1, polish=False)
    return float(res.fun), time.perf_counter() - t0, time.process_time() - c0


def compare_variance(args, det, n_classes, part, thresholds, tmp):
    print(f"\nvariance calibrators: MCA (design), gamma {REG_GAMMA}, seven outputs, {len(thresholds)} thresholds")
    print(f"{'configuration':<17} {'scipy DE s':>10} {'auto s':>8} {'vs DE':>7} {'max vs calib DE':>15} "
          f"{'vs scipy DE':>11} {'lower than calib DE':>19} {'fails':>6} {'above scipy DE':>14}")
    names = ["x", "y", "z", "l", "w", "h", "yaw"]
    totals = [0.0, 0.0]
    cpu_totals = [0.0, 0.0]  # scipy DE's fit CPU, calib's processes' CPU
    for method, scope in (c.split(":") for c in args.reg_configs.split(",")):
        scipy_de, de_s, de_cpu = {}, 0.0, 0.0
        for k, t in enumerate(thresholds):
            for cls, j, v, r, z, yaw in variance_slices(det, n_classes, part, t, scope, args.min_class_samples):
                value, seconds, cpu = scipy_mca_fit(method, v, r, z, yaw)
                scipy_de[(k, cls, j)] = value
                de_s += seconds
                de_cpu += cpu
        common = ["fit", "--data", args.data, "--task", "reg", "--method", method, "--scope", scope,
                  "--thresholds", args.thresholds, "--calib-fraction", str(args.calib_fraction)]
        if scope == "classwise":
            common += ["--min-class-samples", str(args.min_class_samples)]
        if method == "DA-TS":
            common += ["--gamma", str(REG_GAMMA)]
        # calib's DE at auto's own seed (the default): auto's DE and Depth
        # searches run it first (docs/fitting.md).
        _, de = run_calib(args, common + ["--fitter", "de"], f"{tmp}/de.json", 1)
        auto_cpu = []
        auto_s, auto = run_calib(args, common, f"{tmp}/auto.json", args.runs, auto_cpu)
        cpu_totals = [cpu_totals[0] + de_cpu, cpu_totals[1] + auto_cpu[0]]
        outputs = lambda r: r["outputs"]  # noqa: E731
        av, dv = record_values(auto, scope, outputs), record_values(de, scope, outputs)
        diffs_de = [av[key][o] - dv[key][o] for key in av for o in names]
        diffs_scipy = [av[key][names[j]] - scipy_de[key + (j,)] for key in av for j in range(7)]
        fails = sum(a > 1e-9 for a in diffs_de)
        totals = [totals[0] + de_s, totals[1] + auto_s]
        print(f"{method + ' ' + scope:<17} {de_s:>10.2f} {auto_s:>8.3f} {de_s / auto_s:>6.1f}x "
              f"{max(diffs_de):>+15.1e} {max(diffs_scipy):>+11.1e} "
              f"{sum(d < -1e-9 for d in diffs_de):>12}/{len(diffs_de):<6} {fails:>3}/{len(diffs_de)} "
              f"{sum(d > 1e-9 for d in diffs_scipy):>10}/{len(diffs_scipy)}"
              f"   CPU: scipy DE {de_cpu:.2f} s, auto {auto_cpu[0]:.3f} s, {de_cpu / auto_cpu[0]:.1f}x")
    print(f"{'all':<17} {totals[0]:>10.2f} {totals[1]:>8.3f} {totals[0] / totals[1]:>6.1f}x   (target 20x)")
    print(f"{'all, CPU seconds':<17} scipy DE {cpu_totals[0]:.2f} s, calib auto processes {cpu_totals[1]:.3f} s: "
          f"{cpu_totals[0] / cpu_totals[1]:.1f}x (load now {os.getloadavg()[0]:.1f})")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("calib")
    parser.add_argument("data")
    parser.add_argument("--task", default="both", choices=["cls", "reg", "both"])
    parser.add_argument("--thresholds", default="0.05:0.60:0.05")
    parser.add_argument("--calib-fraction", type=float, default=0.4)
    parser.add_argument("--runs", type=int, default=3, help="calib auto runs (median); the others run once")
    parser.add_argument("--configs", default="TS:global,PS:global,DA-TS:global,DA-PS:global,Beta:global,"
                        "TS:classwise,PS:classwise,DA-TS:classwise,DA-PS:classwise,Beta:classwise")
    parser.add_argument("--reg-configs", default="TS:global,DA-TS:global,TS:classwise,DA-TS:classwise")
    parser.add_argument("--min-class-samples", type=int, default=50)
    parser.add_argument("--in-process", default="",
                        help="directory of the built calib Python package: also time calib.fit in this process")
    args = parser.parse_args()
    if args.in_process:
        sys.path.insert(0, args.in_process)
        import calib  # noqa: E402
        args.in_process_detections = calib.read_detections(args.data)
    det, n_classes = cd.read(args.data, ["sample", "label", "logit", "matched", "density", "mean", "var", "gt"])
    part = cd.calibration_part(det["sample"], args.calib_fraction)
    thresholds = cd.grid(args.thresholds) if ":" in args.thresholds else [float(t) for t in args.thresholds.split(",")]
    print(f"data {args.data}: calibration part {int(part.sum())} detections, calib {args.calib}; "
          f"machine load {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        if args.task in ("cls", "both"):
            compare_confidence(args, det, n_classes, part, thresholds, tmp)
        if args.task in ("reg", "both"):
            compare_variance(args, det, n_classes, part, thresholds, tmp)


if __name__ == "__main__":
    main()
