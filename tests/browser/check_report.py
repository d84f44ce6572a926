#!/usr/bin/env python3
"""Checks a calib report as Chromium rendered it, against the metrics files.

usage: check_report.py DOM.html RESULTS_DIR SCREENSHOT.png CHROMIUM.log

The expected figures, best marks and density-aware marks are worked out here
from results/metrics/*.json, independently of the C++ report code.
"""
import glob
import json
import os
import struct
import sys
import zlib
from html.parser import HTMLParser

failures = []


def check(ok, what):
    if not ok:
        failures.append(what)


class Dom(HTMLParser):
    """Sections (by id) with their chart count, tables with their cells."""

    def __init__(self):
        super().__init__()
        self.section = None
        self.charts = {}
        self.scripts = 0
        self.external = []
        self.tables = {}
        self.table = None
        self.row = None
        self.cell = None
        self.bars = []  # error bars: (section, title)
        self.bar = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if a.get(key, "").startswith(("http:", "https:", "//")):
                self.external.append(a[key])
        if tag == "script":
            self.scripts += 1
        if tag == "section":
            self.section = a.get("id")
            self.charts.setdefault(self.section, 0)
        if tag == "svg" and "chart" in a.get("class", "").split():
            self.charts[self.section] = self.charts.get(self.section, 0) + 1
        if tag == "table" and a.get("id", "").startswith("table-"):
            self.table = self.tables.setdefault(a["id"][6:], [])
        if tag == "tr" and self.table is not None:
            self.row = []
        if tag in ("td", "th") and self.row is not None:
            self.cell = {"tag": tag, "class": a.get("class", ""), "text": ""}
        if tag == "path" and "error-bar" in a.get("class", "").split():
            self.bar = [self.section, ""]
        if tag == "span" and self.cell is not None:
            self.cell["class"] += " has-" + a.get("class", "")

    def handle_endtag(self, tag):
        if tag == "path" and self.bar is not None:
            self.bars.append(tuple(self.bar))
            self.bar = None
        if tag in ("td", "th") and self.cell is not None:
            self.row.append(self.cell)
            self.cell = None
        if tag == "tr" and self.row is not None:
            self.table.append(self.row)
            self.row = None
        if tag == "table":
            self.table = None
        if tag == "section":
            self.section = None

    def handle_data(self, data):
        if self.bar is not None:
            self.bar[1] += data
        if self.cell is not None:
            self.cell["text"] += data


def label(m):
    a = m.get("artefact")
    if not a:
        return "uncalibrated"
    text = a["method"] + " " + a["scope"]
    if a["method"].startswith("DA-"):
        text += " g=%g" % a["gamma"]
    return text


HIGHER_IS_BETTER = ("map", "nds")


def figure(m, metric):
    """A result's figure as the tables show it: detection quality (mAP,
    NDS) in percent from the `detection` member, the rest from `metrics`."""
    if metric in HIGHER_IS_BETTER:
        q = m.get("detection") or {}
        v = q.get({"map": "mean_ap", "nds": "nd_score"}[metric])
        return None if v is None else 100 * v
    return m["metrics"].get(metric)


def check_table(dom, results, name, task, metrics):
    rows = dom.tables.get(name)
    check(rows is not None, "no table " + name)
    if not rows:
        return
    by_label = {}
    for m in results:
        if m["split"] == "val-test" and (not m.get("artefact") or m["artefact"]["task"] == task):
            by_label[label(m)] = m
    body = rows[1:]  # the first row is the header
    check(len(body) == len(by_label), "%s: %d rows, %d results" % (name, len(body), len(by_label)))
    for k, metric in enumerate(metrics):
        values = [v for v in (figure(m, metric) for m in by_label.values()) if v is not None]
        best = (max if metric in HIGHER_IS_BETTER else min)(values) if values else None
        for row in body:
            text = row[0]["text"].strip()
            m = by_label.get(text)
            check(m is not None, "%s: row %r has no metrics file" % (name, text))
            if m is None:
                continue
            v = figure(m, metric)
            cell = row[k + 1]
            shown = cell["text"].replace("\u25bc", "").replace("\u25b2", "").strip()
            # With --bootstrap: the figure and half its interval's width.
            interval = (m.get("intervals") or {}).get(metric) or \
                ((m.get("detection") or {}).get("intervals") or {}).get(metric)
            want_text = "-" if v is None else "%.3f" % v
            if v is not None and interval:
                want_text += " \u00b1 %.3f" % ((interval[1] - interval[0]) / 2)
            check(shown == want_text, "%s %s %s: %r for %r" % (name, text, metric, shown, want_text))
            check(("best" in cell["class"].split()) == (v is not None and v == best),
                  "%s %s %s: best mark wrong" % (name, text, metric))
            a = m.get("artefact")
            naive = None
            if a and a["method"].startswith("DA-"):
                naive = by_label.get(a["method"][3:] + " " + a["scope"])
            want = ""
            w = figure(naive, metric) if naive else None
            if v is not None and w is not None and v != w:
                if "bootstrap" not in m:
                    want = "better" if (v > w) == (metric in HIGHER_IS_BETTER) else "worse"
                else:
                    # Only where the paired interval against the naive method excludes 0.
                    pair = [c for c in m.get("comparisons", [])
                            if c["b"] == naive["label"] and c["metric"] == metric]
                    iv = pair[0]["interval"] if pair else None
                    higher = metric in HIGHER_IS_BETTER
                    want = "" if not iv else \
                        ("better" if (iv[0] > 0) == higher else "worse") if (iv[0] > 0 or iv[1] < 0) else ""
            got = "better" if "has-better" in cell["class"] else "worse" if "has-worse" in cell["class"] else ""
            check(got == want, "%s %s %s: mark %r, expected %r" % (name, text, metric, got, want))


def png_pixels(path):
    """(width, height, set of distinct colours, share of non-white pixels)."""
    data = open(path, "rb").read()
    check(data[:8] == b"\x89PNG\r\n\x1a\n", "screenshot is not a PNG")
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", chunk)
            if depth != 8 or colour not in (2, 6) or interlace:
                raise SystemExit("screenshot: unsupported PNG format (depth %d, colour %d)" % (depth, colour))
            bpp = 4 if colour == 6 else 3
        elif kind == b"IDAT":
            idat += chunk
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = width * bpp
    previous = bytearray(stride)
    colours, inked = set(), 0
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            left = line[i - bpp] if i >= bpp else 0
            up = previous[i]
            if f == 1:
                line[i] = (line[i] + left) & 255
            elif f == 2:
                line[i] = (line[i] + up) & 255
            elif f == 3:
                line[i] = (line[i] + ((left + up) >> 1)) & 255
            elif f == 4:
                ul = previous[i - bpp] if i >= bpp else 0
                p = left + up - ul
                pa, pb, pc = abs(p - left), abs(p - up), abs(p - ul)
                line[i] = (line[i] + (left if pa <= pb and pa <= pc else up if pb <= pc else ul)) & 255
        for x in range(0, stride, bpp):
            px = bytes(line[x:x + 3])
            colours.add(px)
            if px != b"\xff\xff\xff":
                inked += 1
        previous = line
    return width, height, colours, inked / float(width * height)


def check_error_bars(dom, results):
    """The shift and gamma charts draw error bars, each the interval of some
    metrics file of its line's label (titles print 3 significant digits;
    gamma lines are labelled by method and scope, without the gamma)."""
    known = set()
    for m in results:
        for metric in ("dece", "mca_xyz"):
            iv = (m.get("intervals") or {}).get(metric)
            if iv:
                bounds = "[%.3g, %.3g]" % (iv[0], iv[1])
                known.add("%s: %s" % (label(m), bounds))
                known.add("%s: %s" % (label(m).split(" g=")[0], bounds))
    for section in ("shift", "gamma"):
        bars = [title for s, title in dom.bars if s == section]
        check(len(bars) > 0, "section %s: no error bars" % section)
        for title in bars:
            check(title in known, "section %s: error bar %r is no metrics file's interval" % (section, title))


def check_estimator_table(dom, results_dir):
    """The density estimator ablation (calib sweep --density-estimators): per
    estimator of the manifest, each density-aware classification row's D-ECE
    on the val test part (with half its interval) and its mean over the
    severity-3 splits, from DIR/estimators/<name>/metrics/."""
    manifest = json.load(open(os.path.join(results_dir, "sweep-run.json")))
    ablation = manifest["settings"].get("density_ablation")
    check(ablation is not None, "the sweep ran no estimator ablation")
    rows = dom.tables.get("density-estimators-classification")
    check(rows is not None, "no table density-estimators-classification")
    if not ablation or not rows:
        return
    header = [c["text"].strip() for c in rows[0]]
    body = {r[0]["text"].strip(): r for r in rows[1:]}
    seen = 0
    for name in ablation["estimators"]:
        files = glob.glob(os.path.join(results_dir, "estimators", name, "metrics", "cls-DA-*.json"))
        by_id = {}
        for path in files:
            m = json.load(open(path))
            by_id.setdefault(m["label"], {})[m["split"]] = m
        for ident, splits in by_id.items():
            m = splits["val-test"]
            row = body.get("cls " + label(m))
            check(row is not None, "estimator table: no row for %s" % ident)
            if row is None:
                continue
            v = m["metrics"]["dece"]
            iv = (m.get("intervals") or {}).get("dece")
            want = "%.3f" % v + (" \u00b1 %.3f" % ((iv[1] - iv[0]) / 2) if iv else "")
            shown = row[header.index(name + " dece val-test")]["text"].strip()
            check(shown == want, "estimator table %s %s val-test: %r for %r" % (name, ident, shown, want))
            sev3 = [s["metrics"]["dece"] for k, s in splits.items() if k.endswith("-3")]
            want3 = "%.3f" % (sum(sev3) / len(sev3)) if sev3 else "-"
            shown3 = row[header.index(name + " dece sev-3")]["text"].strip()
            check(shown3 == want3, "estimator table %s %s sev-3: %r for %r" % (name, ident, shown3, want3))
            seen += 1
    check(seen >= 2, "estimator table: %d density-aware rows checked" % seen)


def check_density_charts(dom, results):
    """The density figure: one histogram chart per corruption (splits named
    <corruption>-<severity>) whose uncalibrated split carries a density."""
    corruptions = set()
    for m in results:
        split = m.get("split", "")
        head, _, severity = split.rpartition("-")
        if m.get("label") == "uncalibrated" and head and severity.isdigit():
            corruptions.add(head)
    check(dom.charts.get("density", 0) == len(corruptions),
          "section density: %d charts for %d corruptions %r" % (dom.charts.get("density", 0), len(corruptions),
                                                                sorted(corruptions)))


def main():
    dom_path, results_dir, png, log = sys.argv[1:5]
    dom = Dom()
    dom.feed(open(dom_path, encoding="utf-8").read())
    results = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(results_dir, "metrics", "*.json")))]
    check(len(results) > 0, "no metrics files")
    for section in ("shift", "gamma", "reliability", "coverage", "mahalanobis", "density"):
        check(dom.charts.get(section, 0) >= 1, "section %s: no chart (%r)" % (section, dom.charts))
    check("headline" in dom.charts, "no headline section")
    check(dom.charts.get("headline", 0) == 0, "the headline holds charts; it should hold the tables")
    check_table(dom, results, "classification", "classification", ["dece", "laece", "laace", "map", "nds"])
    check(any(m.get("detection") for m in results), "no metrics file carries detection quality")
    check_table(dom, results, "regression", "regression", ["mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"])
    check_error_bars(dom, results)
    check_density_charts(dom, results)
    check_estimator_table(dom, results_dir)
    check(dom.scripts == 0, "the page holds %d scripts" % dom.scripts)
    check(not dom.external, "external resources: %r" % dom.external)
    errors = [l for l in open(log, errors="replace") if "CONSOLE" in l or "Uncaught" in l]
    check(not errors, "console messages: %r" % errors[:3])
    width, height, colours, inked = png_pixels(png)
    check((width, height) == (1400, 900), "screenshot is %dx%d" % (width, height))
    check(len(colours) >= 50, "screenshot has %d colours: blank?" % len(colours))
    check(inked >= 0.02, "screenshot is %.1f%% non-white: blank?" % (100 * inked))
    print("report_browser: charts per section %r; %d colours, %.1f%% non-white pixels in the screenshot"
          % (dom.charts, len(colours), 100 * inked))
    if failures:
        print("\n".join("FAIL: " + f for f in failures))
        sys.exit(1)


main()
