#!/usr/bin/env python3
"""Side-by-side report of one colmap-regress run: OUT/report.json and
OUT/report.md from OUT/{colmap,mvg}/eval.json (mvg-eval models), the stage
times OUT/times/PIPELINE.STAGE (GNU time "%e %M": wall seconds, peak RSS KiB)
and OUT/*/FAILED. Format: docs/formats.md ("colmap-regress report").

Usage: report.py OUT SCENE THREADS
       report.py --markdown REPORT_JSON   (report.md from report.json, on stdout)
"""
import json
import os
import re
import subprocess
import sys

PIPELINES = ("colmap", "mvg")
# Stage order as run (times/ holds one file per stage that started).
STAGES = {"colmap": ["feature_extractor", "exhaustive_matcher", "mapper"],
          "mvg": ["match", "import_matches", "essential", "sfm", "triangulate", "bundle"]}
# Figures copied from mvg-eval's JSON; the ones that must not depend on the run's timing.
EVAL_KEYS = ["registered", "reference_images", "registered_fraction", "auc", "median_rotation_error_deg",
             "mean_rotation_error_deg", "median_center_error", "median_center_error_relative", "points3D",
             "mean_reprojection_error_px", "mean_track_length", "extent"]


def colmap_version():
    try:
        text = subprocess.run(["colmap", "help"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return "COLMAP"
    match = re.search(r"COLMAP (\d[\w.]*)", text)
    return "COLMAP " + match.group(1) if match else "COLMAP"


def read(path):
    with open(path) as f:
        return f.read().strip()


def pipeline_result(out, name):
    result = {}
    failed = os.path.join(out, name, "FAILED")
    result["status"] = "failed: " + read(failed) if os.path.exists(failed) else "ok"
    if name == "colmap":
        result["chain"] = colmap_version() + ": feature_extractor, exhaustive_matcher, mapper (CPU)"
    else:
        result["chain"] = read(os.path.join(out, name, "CHAIN"))
    stages = []
    for stage in STAGES[name]:
        path = os.path.join(out, "times", name + "." + stage)
        if not os.path.exists(path):
            continue
        # GNU time writes "Command exited with non-zero status N" before the figures on failure.
        fields = read(path).splitlines()[-1].split()
        stages.append({"stage": stage, "time_s": float(fields[0]), "peak_memory_mb": round(int(fields[1]) / 1024, 1)})
    result["stages"] = stages
    result["time_s"] = round(sum(s["time_s"] for s in stages), 2)
    result["peak_memory_mb"] = max((s["peak_memory_mb"] for s in stages), default=0)
    eval_path = os.path.join(out, name, "eval.json")
    if result["status"] == "ok" and os.path.exists(eval_path):
        with open(eval_path) as f:
            figures = json.load(f)
        for key in EVAL_KEYS:
            result[key] = figures.get(key)
        result["plots"] = "plots/" + name
    return result


def fmt(value, spec):
    return "-" if value is None else format(value, spec)


def markdown(report):
    cols = [report[p] for p in PIPELINES]
    def row(label, f):
        return "| " + label + " | " + " | ".join(f(c) for c in cols) + " |"
    def figure(key, spec):
        return lambda c: fmt(c.get(key), spec)
    def auc(t):
        return lambda c: fmt(c["auc"][t] * 100, ".2f") if c.get("auc") else "-"
    lines = [f"# colmap-regress: {report['scene']}", "",
             f"{report['reference_images']} views, camera model {report['camera_model']} (the rig's: "
             f"{report['rig_camera_model']}, its parameters not given), "
             f"{report['threads']} threads; errors after a similarity alignment to the rig's truth (mvg-eval models).",
             "", "| | COLMAP | mvg |", "| --- | --- | --- |",
             row("status", lambda c: c["status"]),
             row("registered", lambda c: "-" if c.get("registered") is None else
                 f"{c['registered']} / {report['reference_images']}")]
    lines += [row(f"AUC@{t} deg (%)", auc(t)) for t in ("1", "2", "5", "10")]
    lines += [row("median rotation error (deg)", figure("median_rotation_error_deg", ".4f")),
              row("median centre error (% of extent)",
                  lambda c: fmt(None if c.get("median_center_error_relative") is None
                                else 100 * c["median_center_error_relative"], ".4f")),
              row("points", figure("points3D", "d")),
              row("mean reprojection error (px)", figure("mean_reprojection_error_px", ".3f")),
              row("mean track length", figure("mean_track_length", ".2f")),
              row("time (s, sum of stages)", figure("time_s", ".1f")),
              row("peak memory (MB, largest stage)", figure("peak_memory_mb", ".0f")),
              "", "Chains: COLMAP: " + cols[0]["chain"] + "; mvg: " + cols[1]["chain"] + ".", "",
              "| pipeline | stage | wall time (s) | peak memory (MB) |", "| --- | --- | --- | --- |"]
    for p in PIPELINES:
        lines += [f"| {p} | {s['stage']} | {s['time_s']:.2f} | {s['peak_memory_mb']:.0f} |" for s in report[p]["stages"]]
    plotted = [p for p in PIPELINES if report[p].get("plots")]
    if plotted:
        lines += ["", "Plots (mvg-eval --plots): " + ", ".join(report[p]["plots"] + "/" for p in plotted) +
                  " each with rotation_errors.png, center_errors.png, auc.png, cameras_topdown.png.", ""]
        lines += [f"![{p}: pose AUC]({report[p]['plots']}/auc.png)" for p in plotted]
    return "\n".join(lines) + "\n"


def write_atomic(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--markdown":
        # report.md is a function of report.json alone: the round trip the tests check.
        try:
            with open(sys.argv[2]) as f:
                report = json.load(f)
            sys.stdout.write(markdown(report))
        except (OSError, ValueError, KeyError, TypeError) as e:
            print(f"error: {sys.argv[2]}: not a colmap-regress report.json ({e!r})", file=sys.stderr)
            return 1
        return 0
    if len(sys.argv) != 4:
        print("\n".join(__doc__.strip().splitlines()[-2:]), file=sys.stderr)
        return 2
    out, scene, threads = sys.argv[1], sys.argv[2], int(sys.argv[3])
    cameras = [l.split() for l in open(os.path.join(scene, "gt", "cameras.txt")) if l.strip() and l[0] != "#"]
    images = [n for n in os.listdir(os.path.join(scene, "images")) if not n.startswith(".")]
    report = {"tool": "colmap-regress", "scene": scene, "threads": threads, "rig_camera_model": cameras[0][1],
              "camera_model": read(os.path.join(out, "CAMERA_MODEL")),
              "reference_images": len(images)}
    for p in PIPELINES:
        report[p] = pipeline_result(out, p)
    write_atomic(os.path.join(out, "report.json"), json.dumps(report, indent=1) + "\n")
    write_atomic(os.path.join(out, "report.md"), markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
