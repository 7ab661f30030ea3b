#!/usr/bin/env python3
"""Compare `startrail solve` with astrometry.net on real images, per --refine mode.

For every image and refinement mode: our residual, the distance (arcsec) from our image
centre to astrometry.net's (wcsinfo ra_center/dec_center) for each of its runs, and the RMS
distance (px) between astrometry.net's matched centroids (its .corr file: its own star
detections and catalog stars, not ours) and our projection of its catalog stars with our
attitude and refined camera — an independent check that the refined camera predicts better.

Usage (standard library only):
  for t in 1 2 3; do solve-field --overwrite --no-plots --scale-units degwidth \\
      --scale-low 10 --scale-high 13 --downsample 2 --tweak-order $t --dir ANET/NAME_t$t IMAGE
  done
  tools/compare_astrometry_net.py --startrail build/startrail --database db11.bin \\
      --fov-deg 11.4 --epoch 2019.57 --anet ANET IMAGE...
ANET/NAME_tT holds the run with --tweak-order T (NAME = the image's file name without its
extension); the .corr of the T = 2 run (astrometry.net's default) is used for the residuals.
"""
import argparse
import glob
import json
import math
import os
import struct
import subprocess


def read_corr(path):
    """Rows of a .corr FITS binary table: field x, y (0-based) and index RA, Dec (deg)."""
    data = open(path, 'rb').read()
    pos, headers = 0, []
    for _ in range(2):
        cards = []
        while True:
            block = data[pos:pos + 2880]
            pos += 2880
            cards += [block[i * 80:(i + 1) * 80].decode('ascii') for i in range(36)]
            if any(c.startswith('END') for c in cards[-36:]):
                break
        headers.append(cards)
    value = lambda key: int(next(c for c in headers[1] if c.startswith(key)).split('=')[1].split('/')[0])
    width, rows = value('NAXIS1 '), value('NAXIS2 ')
    if width != 88:
        raise SystemExit(f'{path}: unexpected .corr row layout ({width} bytes)')
    out = []
    for i in range(rows):
        r = struct.unpack('>8d2id2f', data[pos + 88 * i:pos + 88 * (i + 1)])
        out.append((r[0] - 1, r[1] - 1, r[6], r[7]))  # FITS pixels are 1-based
    return out


def unit(ra, dec):
    ra, dec = math.radians(ra), math.radians(dec)
    return (math.cos(dec) * math.cos(ra), math.cos(dec) * math.sin(ra), math.sin(dec))


def rotate(q, v):
    """Hamilton quaternion (w, x, y, z), inertial → camera: q v q*."""
    w, x, y, z = q
    R = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    return [sum(R[i][j] * v[j] for j in range(3)) for i in range(3)]


def separation_arcsec(a, b):
    (r1, d1), (r2, d2) = [(math.radians(r), math.radians(d)) for r, d in (a, b)]
    c = math.sin(d1) * math.sin(d2) + math.cos(d1) * math.cos(d2) * math.cos(r1 - r2)
    return math.degrees(math.acos(min(1.0, c))) * 3600


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('images', nargs='+')
    ap.add_argument('--startrail', required=True)
    ap.add_argument('--database', required=True)
    ap.add_argument('--fov-deg', default='11.4')
    ap.add_argument('--epoch', default='2000')
    ap.add_argument('--anet', required=True, help='folder of the solve-field runs')
    ap.add_argument('--refine', default='none,focal,focal+k1,focal+center+k1')
    args = ap.parse_args()
    for image in args.images:
        name = os.path.splitext(os.path.basename(image))[0]
        centres = {}
        for t in (1, 2, 3):
            wcs = glob.glob(os.path.join(args.anet, f'{name}_t{t}', '*.wcs'))
            if not wcs:
                continue
            info = subprocess.run(['wcsinfo', wcs[0]], capture_output=True, text=True, check=True)
            kv = dict(line.split(None, 1) for line in info.stdout.splitlines() if ' ' in line)
            centres[t] = (float(kv['ra_center']), float(kv['dec_center']))
        corr = glob.glob(os.path.join(args.anet, f'{name}_t2', '*.corr'))
        stars = read_corr(corr[0]) if corr else []
        print(f'{name}: astrometry.net centres TAN vs SIP2 '
              f'{separation_arcsec(centres[1], centres[2]):.1f}", SIP2 vs SIP3 '
              f'{separation_arcsec(centres[2], centres[3]):.1f}"; {len(stars)} stars in its .corr'
              if len(centres) == 3 else f'{name}:')
        for mode in args.refine.split(','):
            out = subprocess.run([args.startrail, 'solve', image, '--fov-deg', args.fov_deg,
                                  '--database', args.database, '--epoch', args.epoch,
                                  '--refine', mode, '--json'],
                                 capture_output=True, text=True, check=True).stdout
            j = json.loads(out.strip().splitlines()[-1])
            if not j['solved']:
                print(f'  {mode:18s} not solved: {j["reason"]}')
                continue
            c = j['camera']
            q = (j['q0'], j['q1'], j['q2'], j['q3'])
            s2 = 0.0
            for x, y, ra, dec in stars:
                v = rotate(q, unit(ra, dec))
                u, w = v[0] / v[2], v[1] / v[2]
                r2 = u * u + w * w
                k3, p1, p2 = c.get('k3', 0.0), c.get('p1', 0.0), c.get('p2', 0.0)
                radial = 1 + r2 * (c['k1'] + r2 * (c['k2'] + r2 * k3))
                ud = u * radial + 2 * p1 * u * w + p2 * (r2 + 2 * u * u)
                wd = w * radial + p1 * (r2 + 2 * w * w) + 2 * p2 * u * w
                px = c['cx_px'] + c['focal_px'] * ud
                py = c['cy_px'] + c['focal_px'] * wd
                s2 += (px - x) ** 2 + (py - y) ** 2
            dist = ' / '.join(f'{separation_arcsec((j["ra_deg"], j["dec_deg"]), centres[t]):.1f}'
                              for t in sorted(centres))
            corr_rms = f'{math.sqrt(s2 / len(stars)):.3f} px' if stars else '-'
            print(f'  {mode:18s} matched {j["matched"]:3d}, residual {j["residual_arcsec"]:.2f}", '
                  f'freed {c["refined"]:16s} centre vs TAN / SIP2 / SIP3 {dist}"; '
                  f'on its stars {corr_rms}')


if __name__ == '__main__':
    main()
