#!/usr/bin/env python3
"""Streak fragmentation census of extracted points against the simulator's truth.

Each point is given to the truth star whose streak segment (x_mid, y_mid) ± smear_px/2 along
smear_angle_deg it lies on (≤ 2.5 px across, ≤ L/2 + 3 px along; the nearest such segment);
a star with ≥ 2 points is fragmented. Errors are distances to the exposure-averaged truth
position (x_avg, y_avg), px.

  tools/streak_census.py points.csv d1 d2 ...   (each d holds d/points.csv and d/simulated/)
"""
import collections
import csv
import math
import statistics
import sys


def census(folder, points_name):
    truth = collections.defaultdict(list)
    with open(f"{folder}/simulated/truth_stars.csv") as f:
        for r in csv.DictReader(f):
            truth[int(r["frame"])].append(r)
    owners = collections.defaultdict(list)
    unassigned = 0
    with open(f"{folder}/{points_name}") as f:
        for p in csv.DictReader(f):
            frame, x, y = int(p["frame"]), float(p["x"]), float(p["y"])
            best, owner = math.inf, None
            for i, t in enumerate(truth[frame]):
                a, length = math.radians(float(t["smear_angle_deg"])), float(t["smear_px"])
                dx, dy = x - float(t["x_mid"]), y - float(t["y_mid"])
                u = dx * math.cos(a) + dy * math.sin(a)
                v = -dx * math.sin(a) + dy * math.cos(a)
                if abs(v) > 2.5 or abs(u) > length / 2 + 3:
                    continue
                d = abs(v) + max(0.0, abs(u) - length / 2)
                if d < best:
                    best, owner = d, (frame, i)
            if owner is None:
                unassigned += 1
            else:
                owners[owner].append(p)
    fragmented, frag_err, single_err, over_1px = 0, [], [], 0
    for (frame, i), pts in owners.items():
        t = truth[frame][i]
        errs = [math.hypot(float(p["x"]) - float(t["x_avg"]), float(p["y"]) - float(t["y_avg"]))
                for p in pts]
        over_1px += sum(e > 1 for e in errs)
        if len(pts) >= 2:
            fragmented += 1
            frag_err += errs
        else:
            single_err += errs
    rms = lambda e: math.sqrt(sum(v * v for v in e) / len(e)) if e else float("nan")
    return {"stars": sum(len(v) for v in truth.values()), "detected": len(owners),
            "fragmented": fragmented, "fragment_points": len(frag_err),
            "fragment_rms_px": rms(frag_err), "single_rms_px": rms(single_err),
            "all_rms_px": rms(frag_err + single_err), "points_over_1px": over_1px,
            "unassigned_points": unassigned}


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    rows = []
    for folder in sys.argv[2:]:
        r = census(folder, sys.argv[1])
        rows.append(r)
        print(folder, " ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                               for k, v in r.items()))
    if len(rows) > 1:
        for k in ("fragmented", "all_rms_px", "points_over_1px"):
            v = [r[k] for r in rows]
            print(f"{k}: {statistics.mean(v):.3f} ± {statistics.stdev(v):.3f} (mean ± SD), "
                  f"total {sum(v):.3f}")


if __name__ == "__main__":
    main()
