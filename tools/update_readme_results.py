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
                                    "true star images (SNR 5 dB: most stars are below the noise)"),
        ("false detections", f"{m['false_detections_per_frame']:.2f} per frame"),
        (f"centroid RMS ({m['method']})", f"{m['centroid_rms_px']:.4f} px vs exposure-averaged "
                                          f"truth, {m['centroid_rms_mid_px']:.4f} px vs mid-exposure"),
        ("trajectories", f"{m['trajectories']} ({m['fragmented_stars']} of "
                         f"{m['tracked_stars']} stars fragmented)"),
        ("tracking purity / completeness", f"{m['tracking_purity']:.4f} / "
                                           f"{m['tracking_completeness']:.4f}"),
        ("wall time", f"simulate {s['simulate']:.2f} s, extract {s['extract']:.2f} s, "
                      f"track {s['track']:.3f} s"),
    ]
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
