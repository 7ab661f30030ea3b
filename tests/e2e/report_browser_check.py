#!/usr/bin/env python3
"""Renders a startrail report in headless Chromium, as a person would see it, and checks it.

usage: report_browser_check.py REPORT.html [--shots DIR] [--readme-shot PNG]

At two window sizes (1280×900 laptop, 390×844 phone) it checks: the page is not blank
(pixel spread of the screenshot), every plot (svg.plot) is laid out with a non-zero size and
has marks in its data group, no console message of level error/warning, no uncaught
exception, and no request other than the file itself and data: URIs. It talks to Chromium
over the DevTools protocol on a pipe (--remote-debugging-pipe), so it needs nothing but
Python's standard library and Debian's `chromium`. Exit 0 pass, 1 fail, 77 skip (chromium
not installed; ctest reports the test as skipped).
"""
import argparse
import base64
import fcntl
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
import png_util  # noqa: E402

SIZES = [(1280, 900, "laptop"), (390, 844, "phone")]

PLOTS_JS = r"""
(() => {
  const out = [];
  for (const svg of document.querySelectorAll('svg.plot')) {
    const r = svg.getBoundingClientRect();
    const data = svg.querySelector('g.data');
    let marks = 0;
    if (data) marks = data.querySelectorAll('circle, path, rect, image').length;
    const labels = [...svg.querySelectorAll('.axis-label')].map(t => t.textContent.trim());
    out.push({id: svg.id, width: r.width, height: r.height, marks: marks, labels: labels});
  }
  const sections = [...document.querySelectorAll('section')].map(s => ({
    id: s.id, shown: s.classList.contains('shown')}));
  return JSON.stringify({plots: out, sections: sections,
    scrollWidth: document.documentElement.scrollWidth, innerWidth: window.innerWidth});
})()
"""


class Chromium:
    """A headless Chromium driven over the DevTools protocol on fds 3 (in) and 4 (out)."""

    def __init__(self, binary, profile):
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        # Move the child's ends above 10 so the dup2 to 3 and 4 cannot clobber one another.
        a = fcntl.fcntl(to_child_r, fcntl.F_DUPFD, 10)
        b = fcntl.fcntl(from_child_w, fcntl.F_DUPFD, 10)
        os.close(to_child_r)
        os.close(from_child_w)

        def wire():
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [binary, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             "--no-first-run", "--no-default-browser-check", "--disable-extensions",
             "--disable-background-networking", "--disable-sync", "--mute-audio",
             "--remote-debugging-pipe", f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            close_fds=False, preexec_fn=wire)  # close_fds would close 3 and 4 after wire()
        os.close(a)
        os.close(b)
        self._buf = b""
        self._next_id = 0
        self.events = []

    def _read_message(self, deadline):
        while b"\0" not in self._buf:
            if time.time() > deadline:
                raise TimeoutError("no answer from chromium")
            chunk = os.read(self._from_child, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed the pipe")
            self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def send(self, method, params=None, session=None, timeout=60):
        self._next_id += 1
        msg = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        deadline = time.time() + timeout
        while True:
            m = self._read_message(deadline)
            if m.get("id") == self._next_id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def wait_event(self, name, timeout=60):
        deadline = time.time() + timeout
        for i, m in enumerate(self.events):
            if m.get("method") == name:
                return self.events.pop(i)
        while True:
            m = self._read_message(deadline)
            if m.get("method") == name:
                return m
            self.events.append(m)

    def close(self):
        try:
            self.send("Browser.close", timeout=10)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def pixel_stats(path):
    w, h, ch, rows = png_util.read_png(path)
    n, s, s2, distinct = 0, 0.0, 0.0, set()
    for y in range(0, h, 3):
        r = rows[y]
        for x in range(0, w, 3):
            v = r[x * ch] + r[x * ch + 1] + r[x * ch + 2]
            n += 1
            s += v
            s2 += v * v
            if len(distinct) < 5000:
                distinct.add(bytes(r[x * ch:x * ch + 3]))
    m = s / n
    return w, h, (s2 / n - m * m) ** 0.5 / 3, len(distinct)


def check(report, shots_dir, readme_shot):
    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    if not binary:
        print("SKIP: chromium is not installed (Debian package 'chromium'; ./run deps-browser)")
        return 77
    url = "file://" + os.path.abspath(report)
    failures = []
    with tempfile.TemporaryDirectory(prefix="startrail-chromium-") as profile:
        browser = Chromium(binary, profile)
        try:
            target = browser.send("Target.createTarget", {"url": "about:blank"})["targetId"]
            session = browser.send("Target.attachToTarget",
                                   {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Page", "Runtime", "Log", "Network"):
                browser.send(f"{domain}.enable", session=session)
            expected_plots = None
            for width, height, name in SIZES:
                browser.send("Emulation.setDeviceMetricsOverride",
                             {"width": width, "height": height, "deviceScaleFactor": 1,
                              "mobile": width < 600}, session=session)
                browser.events.clear()
                browser.send("Page.navigate", {"url": url}, session=session)
                browser.wait_event("Page.loadEventFired")
                time.sleep(0.3)
                info = json.loads(browser.send(
                    "Runtime.evaluate", {"expression": PLOTS_JS, "returnByValue": True},
                    session=session)["result"]["value"])
                shot = browser.send("Page.captureScreenshot", {"format": "png"}, session=session)
                path = os.path.join(shots_dir, f"report_{name}.png")
                with open(path, "wb") as f:
                    f.write(base64.b64decode(shot["data"]))
                w, h, spread, colours = pixel_stats(path)
                print(f"{name} {width}x{height}: screenshot {path} ({w}x{h}, grey spread "
                      f"{spread:.1f}, {colours} colours), {len(info['plots'])} plots, page "
                      f"width {info['scrollWidth']} px")
                if (w, h) != (width, height):
                    failures.append(f"{name}: screenshot is {w}x{h}")
                if spread < 10 or colours < 20:
                    failures.append(f"{name}: the screenshot looks blank (spread {spread:.1f}, "
                                    f"{colours} colours)")
                if info["scrollWidth"] > width + 1:
                    failures.append(f"{name}: the page is wider than the window "
                                    f"({info['scrollWidth']} px)")
                if not info["plots"]:
                    failures.append(f"{name}: no plot on the page")
                if expected_plots is not None and len(info["plots"]) != expected_plots:
                    failures.append(f"{name}: {len(info['plots'])} plots, expected "
                                    f"{expected_plots}")
                expected_plots = len(info["plots"])
                for p in info["plots"]:
                    if p["width"] < 100 or p["height"] < 80:
                        failures.append(f"{name}: plot {p['id']} is {p['width']:.0f}x"
                                        f"{p['height']:.0f} px")
                    if p["marks"] < 1:
                        failures.append(f"{name}: plot {p['id']} has no marks")
                    if len(p["labels"]) < 2 or not all(p["labels"]):
                        failures.append(f"{name}: plot {p['id']} lacks axis labels")
                for ev in browser.events:
                    method, params = ev.get("method"), ev.get("params", {})
                    if method == "Network.requestWillBeSent":
                        u = params.get("request", {}).get("url", "")
                        if not (u == url or u.startswith("data:")):
                            failures.append(f"{name}: network request to {u}")
                    elif method == "Runtime.consoleAPICalled" and params.get("type") in (
                            "error", "warning", "assert"):
                        failures.append(f"{name}: console {params.get('type')}: "
                                        f"{params.get('args')}")
                    elif method == "Runtime.exceptionThrown":
                        failures.append(f"{name}: exception {params.get('exceptionDetails')}")
                    elif method == "Log.entryAdded" and params.get("entry", {}).get(
                            "level") in ("error", "warning"):
                        failures.append(f"{name}: log {params['entry'].get('text')}")
                if readme_shot and name == "laptop":
                    write_readme_shot(browser, session, readme_shot)
        finally:
            browser.close()
    for f in failures:
        print("FAIL:", f)
    if not failures:
        print("report renders: all plots laid out with marks, no console errors, no network")
    return 1 if failures else 0


def write_readme_shot(browser, session, out):
    """The top of the page (header, run table, star map) at 1280 px, halved to 640 px."""
    shot = browser.send("Page.captureScreenshot",
                        {"format": "png", "captureBeyondViewport": True,
                         "clip": {"x": 0, "y": 0, "width": 1280, "height": 1500, "scale": 1}},
                        session=session)
    tmp = out + ".full.png"
    with open(tmp, "wb") as f:
        f.write(base64.b64decode(shot["data"]))
    img = png_util.read_png(tmp)
    os.remove(tmp)
    png_util.write_png(out, *png_util.crop_shrink(img, 0, 0, img[0], img[1], 2))
    print(f"README screenshot: {out} ({os.path.getsize(out) // 1024} KiB)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("report")
    ap.add_argument("--shots", default=None, help="folder for the screenshots")
    ap.add_argument("--readme-shot", default=None, help="also write the README picture here")
    a = ap.parse_args()
    if not os.path.isfile(a.report):
        print(f"{a.report}: no such file", file=sys.stderr)
        return 1
    shots = a.shots or os.path.dirname(os.path.abspath(a.report))
    os.makedirs(shots, exist_ok=True)
    return check(a.report, shots, a.readme_shot)


if __name__ == "__main__":
    sys.exit(main())
