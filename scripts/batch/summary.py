#!/usr/bin/env python3
"""One summary table over the batch's scenes: OUT/summary.md, OUT/summary.csv
and OUT/summary.json from OUT/NAME/regress/report.json (scripts/colmap-regress),
one row per scene and pipeline, in the order the names are given. A scene
without a report is a row saying so (the table is still written).

Usage: summary.py OUT NAME...
       summary.py --reproducible SUMMARY.json   prints the columns that must
           not depend on where or when the batch ran: scene, pipeline, status,
           views, camera model, registered, chain. Not the errors: COLMAP 3.8 is
           not deterministic (measured: two runs on the same images with one
           thread, identical keypoints, different raw matches and geometries),
           so every figure after its matching varies from run to run.
"""
import csv
import io
import json
import os
import sys

PIPELINES = ("colmap", "mvg")
COLUMNS = ["scene", "pipeline", "status", "views", "camera_model", "registered", "auc1", "auc2", "auc5", "auc10",
           "median_rotation_error_deg", "median_center_error_percent", "points3D", "mean_reprojection_error_px",
           "time_s", "peak_memory_mb", "chain"]
REPRODUCIBLE = ("scene", "pipeline", "status", "views", "camera_model", "registered", "chain")


def rows_of(name, report):
    if report is None:
        return [{"scene": name, "pipeline": p, "status": "no report"} for p in PIPELINES]
    rows = []
    for p in PIPELINES:
        r = report[p]
        auc = r.get("auc") or {}
        rel = r.get("median_center_error_relative")
        rows.append({"scene": name, "pipeline": p, "status": r["status"], "views": report["reference_images"],
                     "camera_model": report["camera_model"], "registered": r.get("registered"),
                     **{f"auc{t}": None if t not in auc else round(100 * auc[t], 2) for t in ("1", "2", "5", "10")},
                     "median_rotation_error_deg": r.get("median_rotation_error_deg"),
                     "median_center_error_percent": None if rel is None else 100 * rel,
                     "points3D": r.get("points3D"), "mean_reprojection_error_px": r.get("mean_reprojection_error_px"),
                     "time_s": r.get("time_s"), "peak_memory_mb": r.get("peak_memory_mb"), "chain": r["chain"]})
    return rows


def cell(value, spec=""):
    if value is None:
        return "-"
    return format(value, spec) if spec else str(value)


def markdown(rows):
    lines = ["| scene | pipeline | registered | AUC@1 | AUC@2 | AUC@5 | AUC@10 | median rot (deg) | median centre (%) "
             "| points | reproj (px) | time (s) | peak mem (MB) |", "|" + " --- |" * 13]
    for r in rows:
        reg = "-" if r.get("registered") is None else f"{r['registered']}/{r['views']}"
        if r["status"] != "ok":
            reg += f" ({r['status']})"
        lines.append("| " + " | ".join([
            r["scene"], r["pipeline"], reg, cell(r.get("auc1"), ".2f"), cell(r.get("auc2"), ".2f"),
            cell(r.get("auc5"), ".2f"), cell(r.get("auc10"), ".2f"), cell(r.get("median_rotation_error_deg"), ".4f"),
            cell(r.get("median_center_error_percent"), ".4f"), cell(r.get("points3D")),
            cell(r.get("mean_reprojection_error_px"), ".3f"), cell(r.get("time_s"), ".1f"),
            cell(r.get("peak_memory_mb"), ".0f")]) + " |")
    scenes = sorted({r["scene"] for r in rows})
    lines.append("")
    for p in PIPELINES:
        mine = [r for r in rows if r["pipeline"] == p]
        full = sum(1 for r in mine if r.get("registered") is not None and r["registered"] == r["views"])
        aucs = [r["auc1"] if r.get("auc1") is not None else 0.0 for r in mine]
        times = [r["time_s"] for r in mine if r.get("time_s") is not None]
        lines.append(f"{p}: every view registered in {full} of {len(scenes)} scenes, mean AUC@1 "
                     f"{sum(aucs) / max(len(aucs), 1):.2f}% (failures count 0), total time {sum(times):.1f} s.")
    chains = sorted({r["chain"] for r in rows if r["pipeline"] == "mvg" and r.get("chain")})
    lines.append("mvg chain: " + "; ".join(chains) + ".")
    return "\n".join(lines) + "\n"


def write_atomic(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def main(argv):
    if len(argv) == 3 and argv[1] == "--reproducible":
        with open(argv[2]) as f:
            rows = json.load(f)["rows"]
        print(json.dumps([{k: r.get(k) for k in REPRODUCIBLE} for r in rows], indent=1))
        return 0
    if len(argv) < 3:
        print(__doc__.strip().split("\n\n")[1], file=sys.stderr)
        return 2
    out, names = argv[1], argv[2:]
    rows = []
    for name in names:
        path = os.path.join(out, name, "regress", "report.json")
        report = None
        if os.path.exists(path):
            with open(path) as f:
                report = json.load(f)
        rows += rows_of(name, report)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: ("" if r.get(k) is None else r[k]) for k in COLUMNS})
    write_atomic(os.path.join(out, "summary.csv"), text.getvalue())
    write_atomic(os.path.join(out, "summary.json"), json.dumps({"scenes": names, "rows": rows}, indent=1) + "\n")
    table = markdown(rows)
    write_atomic(os.path.join(out, "summary.md"), table)
    sys.stdout.write(table)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
