#!/usr/bin/python3
"""Robustness matrix of `startrail solve` on variants of real images.

A DEVELOPMENT tool, not part of the build, CI or the tests: it needs Debian's /usr/bin/python3
with numpy and PIL (python3-numpy, python3-pil), installed for development only. The tests
that guard the fixes found with it generate their variants with startrail's own C++ code.

For every source image it writes variants to --work (formats: 8-bit PNG linear and sRGB-
stretched, JPEG 85/60 in RGB and grey, rotated, mirrored, cropped, resampled, wrong stated
field, sky gradient + vignetting, a bright and a dark foreground, hot pixels, added noise,
an RGB version with channel gains, lens distortion, a 4000 x 3000 canvas), runs
`startrail solve VARIANT --fov-deg F --database DB --json` on each and compares the answer
with the solve of the source image: the angle between the two image-centre directions
(arcsec; every geometric variant keeps the image centre on the same sky point) and the roll
difference after the transform's expected change (a display rotation by +a counterclockwise
adds +a to the roll, see attitude/README.md "Roll convention").

Verdicts: ok (solved, centre within 5 source pixels and roll within 0.5 deg; a mirrored
image must be solved with "mirrored": true, and its roll is the un-mirrored image's, i.e. the
source's; refused only by a solver that did not search the mirrored parity: no "parity" key
or --parity normal), WRONG (solved, confidently, elsewhere, or with the wrong parity: a
mirror as ordinary or an ordinary image as mirrored), FAIL (not solved although a user would
expect it), refused (not solved where the catalog cannot support it: noted per variant).

Usage:
  /usr/bin/python3 tools/solve_robustness.py --startrail build/startrail --work /tmp/rob \\
      [--sources real,lost] [--only VARIANT,...] [--markdown table.md] [--json-out rows.json] \\
      [-- MORE SOLVE OPTIONS]
Databases are built once per stated field with `startrail database` into --work/db.
"""
import argparse
import json
import math
import os
import struct
import subprocess
import sys
import time
import zlib

import numpy as np
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.path.normpath(os.path.join(HERE, '..', '..', 'shared', 'data'))

# name, path, horizontal field (deg), database magnitude limit, epoch
SOURCES = {
    'real': [
        ('Alt40', 'real/2019-07-29T204726_Alt40_Azi45_Try1.tiff', 11.4, 7.0, 2019.57),
        ('Alt60', 'real/2019-07-29T204726_Alt60_Azi-135_Try1.tiff', 11.4, 7.0, 2019.57),
    ],
    'lost': [
        ('lost_0', 'lost/lost_0.png', 20.0, 6.5, 2000.0),
        ('lost_2', 'lost/lost_2.png', 20.0, 6.5, 2000.0),
    ],
}


# ---------------------------------------------------------------- writers
def write_png16(path, a):
    """Grey or RGB 16-bit PNG with the standard library (PIL writes no 16-bit RGB)."""
    a = np.clip(np.rint(a), 0, 65535).astype('>u2')
    h, w = a.shape[:2]
    colour = 2 if a.ndim == 3 else 0
    raw = b''.join(b'\x00' + a[y].tobytes() for y in range(h))

    def chunk(kind, body):
        return struct.pack('>I', len(body)) + kind + body + struct.pack(
            '>I', zlib.crc32(kind + body) & 0xffffffff)
    with open(path, 'wb') as f:
        f.write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 16, colour, 0, 0, 0))
                + chunk(b'IDAT', zlib.compress(raw, 6)) + chunk(b'IEND', b''))


def to8(a):
    return np.clip(np.rint(a), 0, 255).astype(np.uint8)


def srgb(x):
    """sRGB transfer curve of linear x in [0, 1]."""
    x = np.clip(x, 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


# ---------------------------------------------------------------- transforms
def resample(a, w, h):
    return np.asarray(Image.fromarray(a.astype(np.float32), 'F').resize((w, h), Image.BICUBIC),
                      dtype=np.float64)


def distort(a, corner_fraction):
    """Radial distortion x_d = x (1 + k r^2) about the centre, k such that the corner moves by
    corner_fraction of its radius (negative: barrel). Bilinear resampling."""
    h, w = a.shape
    cx, cy = (w - 1) / 2, (h - 1) / 2
    rc2 = cx * cx + cy * cy
    k = corner_fraction / rc2
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    dx, dy = xx - cx, yy - cy
    # Output pixel (distorted position) -> source (undistorted): invert by 3 fixed-point steps.
    ux, uy = dx.copy(), dy.copy()
    for _ in range(4):
        s = 1 + k * (ux * ux + uy * uy)
        ux, uy = dx / s, dy / s
    sx, sy = ux + cx, uy + cy
    x0 = np.clip(np.floor(sx).astype(int), 0, w - 2)
    y0 = np.clip(np.floor(sy).astype(int), 0, h - 2)
    fx, fy = np.clip(sx - x0, 0, 1), np.clip(sy - y0, 0, 1)
    out = (a[y0, x0] * (1 - fx) * (1 - fy) + a[y0, x0 + 1] * fx * (1 - fy)
           + a[y0 + 1, x0] * (1 - fx) * fy + a[y0 + 1, x0 + 1] * fx * fy)
    inside = (sx >= 0) & (sx <= w - 1) & (sy >= 0) & (sy <= h - 1)
    return np.where(inside, out, np.median(a))


def skyline(w, h, top_fraction, rng):
    """Row index of the foreground's top edge per column: a ragged roof/tree line."""
    base = h * (1 - top_fraction)
    x = np.arange(w)
    line = base + 0.04 * h * np.sin(x / w * 7.3) + 0.02 * h * np.sin(x / w * 31 + 1)
    # roofs: flat steps; trees: spiky noise
    steps = np.repeat(rng.uniform(-0.05, 0.03, size=w // 64 + 1) * h, 64)[:w]
    spikes = np.convolve(rng.normal(0, 0.02 * h, size=w), np.ones(5) / 5, mode='same')
    return np.clip(line + steps + spikes, 0, h - 1)


def foreground(a, bright, full, noise, rng):
    """Bottom ~30 % replaced: bright textured buildings with lit windows and lamps (bright),
    or a dark silhouette a little below the sky background (not bright)."""
    h, w = a.shape
    top = skyline(w, h, 0.30, rng)
    yy = np.arange(h)[:, None]
    mask = yy >= top[None, :]
    bg = np.median(a)
    if bright:
        # smooth texture: low-passed noise at 10-60 sky sigmas above the sky
        t = rng.normal(0, 1, size=(h // 8 + 2, w // 8 + 2))
        t = resample(t, w, h)
        fg = bg + noise * (35 + 25 * t)
        # lit windows: small rectangles
        for _ in range(150):
            x0, y0 = rng.integers(0, w - 8), rng.integers(int(h * 0.65), h - 6)
            fg[y0:y0 + rng.integers(2, 6), x0:x0 + rng.integers(2, 8)] += noise * rng.uniform(20, 200)
        # lamps: star-like saturated blobs (the trap: brighter than most stars)
        yy2, xx2 = np.mgrid[0:h, 0:w]
        for _ in range(25):
            x0, y0 = rng.uniform(0, w), rng.uniform(h * 0.7, h)
            s = rng.uniform(1.0, 3.0)
            fg += full * rng.uniform(0.3, 3) * np.exp(-((xx2 - x0) ** 2 + (yy2 - y0) ** 2) / (2 * s * s))
        fg += rng.normal(0, noise, size=(h, w))
        fg = np.minimum(fg, full)
    else:
        fg = 0.4 * bg + rng.normal(0, noise * 0.3, size=(h, w))
    return np.where(mask, fg, a)


def build_variants(a, full, fov, rng):
    """(name, array or None for the source file itself, writer, stated fov, roll change,
    mirrored, note). `a` is the grey float image in file units, `full` its full scale."""
    h, w = a.shape
    f_px = (w / 2) / math.tan(math.radians(fov) / 2)
    fov_of = lambda width, f: 2 * math.degrees(math.atan(width / 2 / f))
    bg = np.median(a)
    # sky σ (MAD); at least one 8-bit step, where the sky is nearly one value (LOST's frames)
    noise = max(1.4826 * np.median(np.abs(a - bg)), full / 255)
    lin8 = a * 255.0 / full
    s8 = 255 * srgb(a / full)
    v = []
    v.append(('original', None, None, fov, 0, False))
    v.append(('png8_linear', to8(lin8), 'png8', fov, 0, False))
    v.append(('png8_srgb', to8(s8), 'png8', fov, 0, False))
    for q in (85, 60):
        v.append((f'jpeg{q}_rgb', to8(s8), f'jpeg_rgb{q}', fov, 0, False))
        v.append((f'jpeg{q}_grey', to8(s8), f'jpeg_grey{q}', fov, 0, False))
    v.append(('rot90', np.rot90(a, 1), 'png16', fov_of(h, f_px), 90, False))
    v.append(('rot180', np.rot90(a, 2), 'png16', fov, 180, False))
    v.append(('rot270', np.rot90(a, 3), 'png16', fov_of(h, f_px), -90, False))
    v.append(('mirror', a[:, ::-1], 'png16', fov, 0, True))
    v.append(('crop_half', a[h // 4:h // 4 + h // 2, w // 4:w // 4 + w // 2], 'png16',
              fov_of(w // 2, f_px), 0, False))
    v.append(('crop_quarter', a[3 * h // 8:3 * h // 8 + h // 4, 3 * w // 8:3 * w // 8 + w // 4],
              'png16', fov_of(w // 4, f_px), 0, False))
    v.append(('down2', a[:h // 2 * 2, :w // 2 * 2].reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3)),
              'png16', fov, 0, False))
    v.append(('up2', resample(a, 2 * w, 2 * h), 'png16', fov, 0, False))
    for pct in (-10, -5, 5, 10):
        v.append((f'fov{pct:+d}%', None, None, fov * (1 + pct / 100), 0, False))
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    r2 = ((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2) / (((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2)
    grad = (a - bg) * (1 - 0.6 * r2) + bg * (1 - 0.4 * r2) + 3 * bg * (xx / w + 0.5 * yy / h)
    v.append(('gradient_vignette', np.minimum(grad, full), 'png16', fov, 0, False))
    v.append(('fg_bright', foreground(a, True, full, noise, rng), 'png16', fov, 0, False))
    v.append(('fg_dark', foreground(a, False, full, noise, rng), 'png16', fov, 0, False))
    hot = a.copy()
    idx = rng.choice(h * w, 300, replace=False)
    hot.flat[idx] = np.where(rng.random(300) < 0.5, full, bg + noise * rng.uniform(10, 200, 300))
    v.append(('hot300', np.minimum(hot, full), 'png16', fov, 0, False))
    for k in (1, 3):
        v.append((f'noise{k}x', np.clip(a + rng.normal(0, k * noise, size=a.shape), 0, full), 'png16',
                  fov, 0, False))
    # a high gain that saturates the bright stars: 8x, where the sky noise stays < 7 % of full
    # scale (not LOST's 8-bit frames, whose noise is 5 % already)
    if 8 * noise < full / 15:
        v.append(('saturate8x', np.clip((a - bg) * 8 + bg, 0, full), 'png16', fov, 0, False))
    gains = np.array([1.0, 0.7, 0.45])
    v.append(('rgb16_gains', np.minimum(a[:, :, None] * gains, full), 'png16', fov, 0, False))
    v.append(('rgb8_srgb_gains', to8(255 * srgb(a[:, :, None] * gains / full)), 'png8', fov, 0, False))
    v.append(('barrel1%', distort(a, -0.01), 'png16', fov, 0, False))
    v.append(('barrel3%', distort(a, -0.03), 'png16', fov, 0, False))
    big_w, big_h = 4000, int(round(4000 * h / w))
    v.append(('canvas4000', resample(a, big_w, big_h), 'png16', fov, 0, False))
    v.append(('canvas4000_jpeg', to8(255 * srgb(resample(a, big_w, big_h) / full)), 'jpeg_rgb90', fov,
              0, False))
    return v


def write_variant(path_base, arr, writer, full):
    if writer == 'png16':
        p = path_base + '.png'
        write_png16(p, arr * (65535.0 / full))  # 8-bit sources scaled to 16 bits
    elif writer == 'png8':
        p = path_base + '.png'
        Image.fromarray(arr, 'RGB' if arr.ndim == 3 else 'L').save(p)
    elif writer.startswith('jpeg_rgb'):
        p = path_base + '.jpg'
        Image.fromarray(np.repeat(arr[:, :, None], 3, axis=2) if arr.ndim == 2 else arr, 'RGB').save(
            p, quality=int(writer[8:]))
    elif writer.startswith('jpeg_grey'):
        p = path_base + '.jpg'
        Image.fromarray(arr, 'L').save(p, quality=int(writer[9:]))
    else:
        raise ValueError(writer)
    return p


# ---------------------------------------------------------------- solving
def unit(ra, dec):
    ra, dec = math.radians(ra), math.radians(dec)
    return np.array([math.cos(dec) * math.cos(ra), math.cos(dec) * math.sin(ra), math.sin(dec)])


def database(args, fov, mag, epoch):
    os.makedirs(os.path.join(args.work, 'db'), exist_ok=True)
    p = os.path.join(args.work, 'db', f'db_{fov:.4f}_{mag}_{epoch}.bin')
    if not os.path.exists(p):
        subprocess.run([args.startrail, 'database', '--fov-deg', f'{fov:.6f}', '--mag', str(mag),
                        '--epoch', str(epoch), '--out', p], check=True, stdout=subprocess.DEVNULL)
    return p


def solve(args, path, fov, mag, epoch):
    cmd = [args.startrail, 'solve', path, '--fov-deg', f'{fov:.6f}', '--database',
           database(args, fov, mag, epoch), '--epoch', str(epoch), '--json'] + args.extra
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = (time.perf_counter() - t0) * 1e3
    if r.returncode != 0:
        return {'solved': False, 'reason': f'exit {r.returncode}: {r.stderr.strip()[:200]}',
                'wall_ms': wall}
    j = json.loads(r.stdout.strip().splitlines()[-1])
    j['wall_ms'] = wall
    return j


def write_markdown(path, rows):
    """One row per variant, one column per source: matched stars, centre error (arcsec), roll
    error (deg), time_ms of the solve (read + extract + identify, in-process); '-' = not
    solved (reason in the JSON)."""
    sources = list(dict.fromkeys(r['source'] for r in rows))
    variants = list(dict.fromkeys(r['variant'] for r in rows))
    cell = {(r['source'], r['variant']): r for r in rows}
    with open(path, 'w') as f:
        f.write('| variant | ' + ' | '.join(sources) + ' |\n|---|' + '---|' * len(sources) + '\n')
        for v in variants:
            out = []
            for src in sources:
                r = cell.get((src, v))
                if r is None:
                    out.append('')
                elif not r['solved']:
                    out.append(('refused' if r['verdict'].startswith('ok') else '**not solved**')
                               + f" ({r['time_ms'] or 0:.0f} ms)")
                else:
                    mark = '' if r['verdict'] == 'ok' else ' **WRONG**'
                    out.append(f"{r['matched']} · {r['err_arcsec']:.1f}″ · {r['roll_err_deg']:+.3f}° · "
                               f"{r['time_ms']:.0f} ms{mark}")
            f.write(f'| {v} | ' + ' | '.join(out) + ' |\n')


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--startrail', required=True)
    ap.add_argument('--work', required=True)
    ap.add_argument('--sources', default='real,lost')
    ap.add_argument('--only', default='')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--markdown', default='')
    ap.add_argument('--json-out', default='')
    ap.add_argument('--from-json', default='', help='only write --markdown from a --json-out file')
    ap.add_argument('--small-field-fov', type=float, default=8.0,
                    help='stated fields below this (deg) use --small-field-mag (default 8)')
    ap.add_argument('--small-field-mag', type=float, default=9.0,
                    help='database magnitude limit for small fields (default 9: file 2)')
    ap.add_argument('extra', nargs='*', help='more solve options (after --)')
    args = ap.parse_args()
    if args.from_json:
        write_markdown(args.markdown, json.load(open(args.from_json)))
        return
    only = set(filter(None, args.only.split(',')))
    rows = []
    for group in args.sources.split(','):
        for name, rel, fov, mag, epoch in SOURCES[group]:
            src = os.path.join(SHARED, rel)
            if not os.path.exists(src):
                print(f'skip {name}: {src} absent', file=sys.stderr)
                continue
            im = Image.open(src)
            full = 65535.0 if im.mode.startswith('I') else 255.0
            a = np.asarray(im.convert('L') if im.mode in ('RGB', 'RGBA', 'P') else im, dtype=np.float64)
            rng = np.random.default_rng(args.seed)
            ref = solve(args, src, fov, mag, epoch)
            if not ref.get('solved'):
                print(f'{name}: the source itself is not solved ({ref.get("reason")}); skipped')
                continue
            c_ref = unit(ref['ra_deg'], ref['dec_deg'])
            os.makedirs(os.path.join(args.work, name), exist_ok=True)
            for vname, arr, writer, sfov, droll, mirrored in build_variants(a, full, fov, rng):
                if only and vname not in only:
                    continue
                path = src if arr is None else write_variant(
                    os.path.join(args.work, name, vname.replace('%', 'pct')), arr, writer, full)
                # Small fields need fainter stars than the catalog's usual limit: below
                # --small-field-fov a database to V < --small-field-mag (Stellarium file 2).
                vmag = mag if sfov >= args.small_field_fov else max(mag, args.small_field_mag)
                j = ref if vname == 'original' else solve(args, path, sfov, vmag, epoch)
                row = {'source': name, 'variant': vname, 'fov_stated': sfov,
                       'solved': bool(j.get('solved')), 'matched': j.get('matched', 0),
                       'extracted': j.get('stars_extracted'), 'time_ms': j.get('time_ms'),
                       'wall_ms': j['wall_ms'], 'reason': j.get('reason', ''),
                       'mirrored': j.get('mirrored', False),
                       'parities_tried': j.get('parities_tried')}
                if row['solved']:
                    c = unit(j['ra_deg'], j['dec_deg'])
                    row['err_arcsec'] = math.degrees(math.acos(min(1.0, float(c @ c_ref)))) * 3600
                    dr = j['roll_deg'] - ref['roll_deg'] - droll
                    row['roll_err_deg'] = (dr + 180) % 360 - 180
                    px = 3600 * fov / a.shape[1]  # arcsec per source pixel (approx.)
                    # A mirrored answer's roll is the un-mirrored image's (solve --help): the
                    # source's, so the same roll check holds.
                    if mirrored and not j.get('mirrored'):
                        row['verdict'] = 'WRONG (mirror solved as unmirrored)'
                    elif j.get('mirrored') and not mirrored:
                        row['verdict'] = 'WRONG (ordinary image solved as mirrored)'
                    elif row['err_arcsec'] > 5 * px or abs(row['roll_err_deg']) > 0.5:
                        row['verdict'] = 'WRONG'
                    else:
                        row['verdict'] = 'ok'
                else:
                    # A mirror is refused rightly only where the mirrored parity was not
                    # searched (a solver without --parity, or --parity normal).
                    searched = j.get('parity', 'normal') != 'normal'
                    row['verdict'] = 'ok (refused)' if mirrored and not searched else 'FAIL'
                rows.append(row)
                e = row.get('err_arcsec')
                print(f"{name:7s} {vname:18s} {row['verdict']:12s} matched {row['matched']:4d} "
                      f"of {row['extracted'] or 0:5d}  err {'' if e is None else f'{e:8.1f}'}\" "
                      f"roll {row.get('roll_err_deg', float('nan')):+.3f}  {row['time_ms'] or 0:7.1f} ms "
                      f"(wall {row['wall_ms']:.0f})  {row['reason'][:90]}", flush=True)
    if args.json_out:
        json.dump(rows, open(args.json_out, 'w'), indent=1)
    if args.markdown:
        write_markdown(args.markdown, rows)
    bad = [r for r in rows if r['verdict'] not in ('ok', 'ok (refused)')]
    print(f'{len(rows)} rows, {len(bad)} not ok: ' + ', '.join(f"{r['source']}/{r['variant']}={r['verdict']}"
                                                                for r in bad))


if __name__ == '__main__':
    main()
