#!/usr/bin/env python3
"""Rewrites the results table in README.md from a `startrail demo` metrics.json.

Usage: tools/update_readme_results.py DEMO_DIR/metrics.json [README.md]
(`./run results` runs the demo and then this.)
"""
import json
import sys

BEGIN = "<!-- results:begin -->"
END = "<!-- results:end -->"


def table(m):
    s = m["seconds"]
    rows = [
        ("scenario", f"preset `{m['preset']}`, {m['frames']} frames, seed {m['seed']}; "
                     f"{m['stars_per_frame_mean']:.1f} stars (V < 6) per frame, "
                     f"rate {m['rate_deg_s_mean']:.4f} °/s, smear {m['smear_px_mean']:.2f} px"),
        ("extraction completeness", f"{m['detection_completeness']:.4f} of {m['truth_stars']} "
                                    "true star images"),
        ("false detections", f"{m['false_detections_per_frame']:.2f} per frame"),
        (f"centroid RMS ({m['method']})", f"{m['centroid_rms_px']:.4f} px vs exposure-averaged "
                                          f"truth, {m['centroid_rms_mid_px']:.4f} px vs mid-exposure"),
        ("trajectories", f"{m['trajectories']} ({m['fragmented_stars']} of "
                         f"{m['tracked_stars']} stars fragmented)"),
        ("tracking purity / completeness", f"{m['tracking_purity']:.4f} / "
                                           f"{m['tracking_completeness']:.4f}"),
    ]
    for name, c in m.get("correction", {}).items():
        def f(v, d=4):
            return "—" if v is None else f"{v:.{d}f}"
        if c.get("error"):
            rows.append((f"correction `{name}`", f"not fitted: {c['error']}"))
            continue
        rows.append((f"correction `{name}` ({c['description']})",
                     f"fitted on {c['fit_trajectories']} trajectories; corrected "
                     f"{c['corrected_points']} points ({c['fraction_corrected']:.4f}): RMS "
                     f"{f(c['rms_before_px'])} → {f(c['rms_after_px'])} px, paper metric "
                     f"{f(c['paper_metric_before_px2'], 5)} → {f(c['paper_metric_after_px2'], 5)} px²; "
                     f"all points RMS {f(c['rms_all_before_px'])} → {f(c['rms_all_after_px'])} px; "
                     f"{c['us_per_point']:.2f} µs per point"))
    rows.append(("wall time", f"simulate {s['simulate']:.2f} s, extract {s['extract']:.2f} s, "
                              f"track {s['track']:.3f} s"
                              + (f", fit + correct + evaluate {s['fit_correct_evaluate']:.2f} s"
                                 if "fit_correct_evaluate" in s else "")))
    out = ["| quantity | value |", "|---|---|"]
    out += [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(out)


def main():
    metrics_path = sys.argv[1]
    readme_path = sys.argv[2] if len(sys.argv) > 2 else "README.md"
    m = json.load(open(metrics_path))
    if m.get("format") != "startrail.demo-metrics":
        sys.exit(f"{metrics_path}: not a startrail demo metrics file")
    text = open(readme_path).read()
    if BEGIN not in text or END not in text:
        sys.exit(f"{readme_path}: markers {BEGIN} / {END} not found")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{BEGIN}\n{table(m)}\n{END}{tail}"
    tmp = readme_path + ".tmp"
    open(tmp, "w").write(new)
    import os
    os.replace(tmp, readme_path)
    print(f"updated {readme_path}")


if __name__ == "__main__":
    main()
