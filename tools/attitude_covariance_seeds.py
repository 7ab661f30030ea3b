#!/usr/bin/env python3
"""Identifier attitude error vs its covariance over seeds (simulate → extract → attitude).

For each seed: `startrail simulate --preset P [--slew-rate R --slew-axis 0.8 0.5 0.33]`,
`startrail extract`, `startrail attitude` (outputs kept under --work/sS/; --reuse skips the
steps whose output exists); then per seed the RMS error / RMS predicted σ (cross-boresight,
roll; as `startrail evaluate attitude`), their mean ± SD over the seeds, the frames whose
error exceeds --outlier σ, and with --points the extracted points' normalised errors
z = |p − truth| / (√2 σ) against the simulator's exposure-averaged truth (isolated stars
only: no other simulated star within 12 px, no edge flag), by magnitude, σ and flags.

  tools/attitude_covariance_seeds.py --startrail build/startrail --database db20.bin \
      --work /tmp/slew --seeds 1-8 --slew 2 --frames 60 [--points] [--reuse]
  (db20.bin: startrail database --fov-deg 20.1 --mag 6.5 --out db20.bin)
Static paper case: --slew 0 --frames 120 (the frames of `startrail demo --seed S`).
Extra `attitude` / `extract` options: --attitude-args "..." / --extract-args "..."; with
--attitude-name / --points-name to keep variants side by side (e.g. --attitude-args
"--refine none" --attitude-name att_none.csv: the true focal length).
Python 3 standard library only.
"""
import argparse
import collections
import csv
import math
import os
import shlex
import statistics
import subprocess
import sys

ARCSEC = 180 / math.pi * 3600


def qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def qconj(q):
    return (q[0], -q[1], -q[2], -q[3])


def rotate(q, v):
    return qmul(qmul(q, (0.0, *v)), qconj(q))[1:]


def attitude_error(qe, qt):
    """Cross-boresight and roll error, arcsec (geometry/rotation.cc attitude_error)."""
    dq = qmul(qe, qconj(qt))
    if dq[0] < 0:
        dq = tuple(-c for c in dq)
    zt = rotate(qconj(qt), (0, 0, 1))
    ze = rotate(qconj(qe), (0, 0, 1))
    cross = math.atan2(math.sqrt(sum(c * c for c in (
        zt[1] * ze[2] - zt[2] * ze[1], zt[2] * ze[0] - zt[0] * ze[2],
        zt[0] * ze[1] - zt[1] * ze[0]))), sum(a * b for a, b in zip(zt, ze)))
    roll = 2 * math.atan2(dq[3], dq[0])
    return cross * ARCSEC, roll * ARCSEC


def read(path):
    with open(path) as f:
        return list(csv.DictReader(r for r in f if not r.startswith("#")))


def run(cmd):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}\n{r.stderr}")


def seed_dir(args, seed):
    return os.path.join(args.work, f"s{seed}")


def prepare(args, seed):
    d = seed_dir(args, seed)
    sim = os.path.join(d, "simulated")
    os.makedirs(d, exist_ok=True)
    st = args.startrail
    if not (args.reuse and os.path.exists(os.path.join(sim, "truth_frames.csv"))):
        cmd = [st, "simulate", "--preset", args.preset, "--frames", str(args.frames), "--seed",
               str(seed), "--out", sim]
        if args.slew > 0:
            cmd += ["--slew-rate", str(args.slew), "--slew-axis", "0.8", "0.5", "0.33"]
        run(cmd)
    pts = os.path.join(d, args.points_name)
    if not (args.reuse and os.path.exists(pts)):
        run([st, "extract", sim, "--out", pts] + shlex.split(args.extract_args))
    att = os.path.join(d, args.attitude_name)
    if not (args.reuse and os.path.exists(att)):
        run([st, "attitude", pts, "--camera", os.path.join(sim, "scenario.json"), "--database",
             args.database, "--out", att, "--quiet"] + shlex.split(args.attitude_args))
    return d


def frames_of(d, args):
    truth = {int(r["frame"]): tuple(float(r[f"q{i}"]) for i in range(4))
             for r in read(os.path.join(d, "simulated", "truth_frames.csv"))}
    noise = {int(r["frame"]): float(r["noise_sigma_adu"])
             for r in read(os.path.join(d, "simulated", "truth_frames.csv"))}
    out = []
    for r in read(os.path.join(d, args.attitude_name)):
        if r["status"] != "solved":
            continue
        f = int(r["frame"])
        qe = tuple(float(r[f"q{i}"]) for i in range(4))
        c, rl = attitude_error(qe, truth[f])
        out.append(dict(frame=f, cross=c, roll=rl, sc=float(r["sigma_cross_arcsec"]),
                        sr=float(r["sigma_roll_arcsec"]), chi2=float(r["reduced_chi2"]),
                        matched=int(r["matched"]), noise=noise[f]))
    return out


def rms(v):
    return math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")


def ms(v):
    return (f"{statistics.mean(v):.2f} ± {statistics.stdev(v):.2f}" if len(v) > 1 else
            f"{v[0]:.2f}")


def point_errors(d, args):
    """Extracted points matched to the nearest truth star (x_avg, y_avg) within 2 px."""
    truth = collections.defaultdict(list)
    for t in read(os.path.join(d, "simulated", "truth_stars.csv")):
        truth[int(t["frame"])].append(t)
    out = []
    for p in read(os.path.join(d, args.points_name)):
        f, x, y, s = int(p["frame"]), float(p["x"]), float(p["y"]), float(p["sigma_xy"])
        best, bt = 2.0, None
        for t in truth[f]:
            e = math.hypot(x - float(t["x_avg"]), y - float(t["y_avg"]))
            if e < best:
                best, bt = e, t
        if bt is None or s <= 0:
            continue
        # Isolated stars only (no other simulated star within 12 px, not on the border): a
        # pair's point is its photocentre, which the identifier leaves out anyway.
        bx, by = float(bt["x_avg"]), float(bt["y_avg"])
        if any(t is not bt and math.hypot(float(t["x_avg"]) - bx, float(t["y_avg"]) - by) < 12
               for t in truth[f]) or int(p["flags"]) & 2:
            continue
        out.append(dict(frame=f, hip=int(bt["hip"]), v=float(bt["vmag"]), e=best, sigma=s,
                        z=best / (math.sqrt(2) * s), peak=float(p["peak"]),
                        peak_e=float(bt["peak_e"]), flags=int(p["flags"]),
                        smear=float(bt["smear_px"]), dx=x - float(bt["x_avg"]),
                        dy=y - float(bt["y_avg"])))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--startrail", default="build/startrail")
    ap.add_argument("--database", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--seeds", default="1-8")
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--slew", type=float, default=2.0, help="deg/s; 0 = the preset's motion")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--extract-args", default="")
    ap.add_argument("--attitude-args", default="")
    ap.add_argument("--points-name", default="points.csv")
    ap.add_argument("--attitude-name", default="attitude.csv")
    ap.add_argument("--reuse", action="store_true", help="keep existing outputs")
    ap.add_argument("--outlier", type=float, default=3.0, help="list frames beyond this many σ")
    ap.add_argument("--points", action="store_true", help="point-level normalised errors")
    args = ap.parse_args()
    lo, _, hi = args.seeds.partition("-")
    seeds = list(range(int(lo), int(hi or lo) + 1))

    rc, rr, chi, rmsc, rmsr, outl, allpts, pooled = [], [], [], [], [], [], [], []
    for s in seeds:
        d = prepare(args, s)
        fr = frames_of(d, args)
        pooled += fr
        c = rms([f["cross"] for f in fr]) / rms([f["sc"] for f in fr])
        r = rms([f["roll"] for f in fr]) / rms([f["sr"] for f in fr])
        rc.append(c)
        rr.append(r)
        chi.append(statistics.mean(f["chi2"] for f in fr))
        rmsc.append(rms([f["cross"] for f in fr]))
        rmsr.append(rms([f["roll"] for f in fr]))
        worst = max(fr, key=lambda f: f["cross"] / f["sc"])
        print(f"seed {s}: solved {len(fr)}, cross {rmsc[-1]:.3f}″ / {rms([f['sc'] for f in fr]):.3f}″"
              f" = {c:.2f}, roll {rmsr[-1]:.3f}″ / {rms([f['sr'] for f in fr]):.3f}″ = {r:.2f},"
              f" χ²/ν {chi[-1]:.2f}; worst frame {worst['frame']} "
              f"({worst['cross']:.2f}″ = {worst['cross'] / worst['sc']:.1f} σ)")
        for f in fr:
            if f["cross"] > args.outlier * f["sc"] or abs(f["roll"]) > args.outlier * f["sr"]:
                outl.append((s, f))
        if args.points:
            allpts += [dict(p, seed=s) for p in point_errors(d, args)]
    print(f"\nseeds {seeds[0]}-{seeds[-1]}: cross measured/predicted {ms(rc)}, roll {ms(rr)}, "
          f"χ²/ν {ms(chi)}; RMS cross {ms(rmsc)}″, roll {ms(rmsr)}″")
    pc = rms([f["cross"] for f in pooled]) / rms([f["sc"] for f in pooled])
    pr = rms([f["roll"] for f in pooled]) / rms([f["sr"] for f in pooled])
    print(f"pooled over {len(pooled)} frames: cross {pc:.2f}, roll {pr:.2f}")
    print(f"frames beyond {args.outlier} σ (cross or roll): {len(outl)}")
    for s, f in sorted(outl, key=lambda sf: -sf[1]["cross"] / sf[1]["sc"])[:20]:
        print(f"  seed {s} frame {f['frame']}: cross {f['cross']:.2f}″ ({f['cross'] / f['sc']:.1f} σ),"
              f" roll {f['roll']:.2f}″ ({f['roll'] / f['sr']:.1f} σ), matched {f['matched']},"
              f" χ²/ν {f['chi2']:.2f}, noise {f['noise']:.1f} ADU")
    if args.points and allpts:
        print(f"\nisolated points matched to truth (≤ 2 px): {len(allpts)}; normalised error "
              "z = |p − truth| / (√2 σ), RMS by group:")
        groups = collections.OrderedDict()
        for name, cond in [("V < 1", lambda p: p["v"] < 1), ("V 1–3", lambda p: 1 <= p["v"] < 3),
                           ("V 3–5", lambda p: 3 <= p["v"] < 5), ("V ≥ 5", lambda p: p["v"] >= 5),
                           ("sigma < 0.01 px", lambda p: p["sigma"] < 0.01),
                           ("sigma 0.01–0.03", lambda p: 0.01 <= p["sigma"] < 0.03),
                           ("sigma 0.03–0.1", lambda p: 0.03 <= p["sigma"] < 0.1),
                           ("sigma ≥ 0.1", lambda p: p["sigma"] >= 0.1),
                           ("flag saturated", lambda p: p["flags"] & 1),
                           ("flag streak", lambda p: p["flags"] & 8),
                           ("flag merged", lambda p: p["flags"] & 64),
                           ("flag edge", lambda p: p["flags"] & 2),
                           ("no flag", lambda p: p["flags"] == 0)]:
            g = [p for p in allpts if cond(p)]
            if g:
                zs = [p["z"] for p in g]
                print(f"  {name:18s} n {len(g):6d}  RMS z {rms(zs):6.2f}  median σ "
                      f"{statistics.median(p['sigma'] for p in g):.4f} px  RMS error "
                      f"{rms([p['e'] for p in g]):.4f} px")
        print("  worst 15 by z:")
        for p in sorted(allpts, key=lambda p: -p["z"])[:15]:
            print(f"    seed {p['seed']} frame {p['frame']} HIP {p['hip']} V {p['v']:.2f}: "
                  f"error ({p['dx']:+.4f}, {p['dy']:+.4f}) px, σ {p['sigma']:.4f}, z {p['z']:.1f},"
                  f" peak {p['peak']:.0f} ADU, flags {p['flags']}")


if __name__ == "__main__":
    main()
