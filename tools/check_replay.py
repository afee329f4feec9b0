#!/usr/bin/env python3
"""Opens a replay.html (cdpr_drake.experiment.replay) in headless Chromium and checks that it rendered.

    python tools/check_replay.py results/pd/replay.html --screenshot replay.png

One browser run (Debian's ``chromium``, software WebGL) loads the page from file:// and, once
it has loaded (at the latest after ``--wait-ms``, Chromium's ``--timeout``), dumps the DOM and
takes a screenshot, somewhere in the first seconds of the animation. Not
``--virtual-time-budget``: with Meshcat's endless requestAnimationFrame loop Chromium 156 hung
in about half of the runs here (killed at 40 s; 5 s when it returned).
PASS needs all of:
  * no JavaScript error in the console log ("Uncaught ...", failed resource loads, no WebGL);
  * the DOM has three.js's <canvas> (the Meshcat viewer started) and the replay's legend;
  * the screenshot is not blank: many distinct colours, a non-zero standard deviation, and
    enough saturated pixels above the legend band (the cables and the platform; Meshcat's
    background, grid and the grey frame are all unsaturated).
Prints one verdict line (and the reasons); exit code 0 on PASS, 1 on FAIL, 2 if it can't run.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
         "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--enable-logging=stderr", "--v=0")
#: Console messages that mean the page broke.
ERROR_PATTERNS = (r"Uncaught", r"Failed to load resource", r"Error creating WebGL context",
                  r"WebGL(?: is)? not supported", r"THREE\.WebGLRenderer: .*(?:Error|error)")
CONSOLE = re.compile(r":CONSOLE[^\]]*\]\s*(.*)")
LEGEND_BAND_PX = 90  # the legend overlay sits in the bottom-left corner


def find_browser(name: str | None) -> str | None:
    if name:
        return shutil.which(name) or (name if os.path.exists(name) else None)
    return next((p for p in map(shutil.which, BROWSERS) if p), None)


def run_browser(browser: str, html: Path, screenshot: Path, *, size: tuple[int, int],
                wait_ms: int, timeout: float) -> tuple[str, str]:
    """(dumped DOM, stderr log) of one headless run that also writes ``screenshot``."""
    with tempfile.TemporaryDirectory(prefix="check_replay_profile_") as profile:
        cmd = [browser, *FLAGS, f"--user-data-dir={profile}", f"--screenshot={screenshot}",
               "--dump-dom", f"--window-size={size[0]},{size[1]}",
               f"--timeout={wait_ms}", html.resolve().as_uri()]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                              errors="replace")
    return done.stdout, done.stderr


def console_errors(log: str) -> tuple[list[str], list[str]]:
    """(error messages, all console messages) of a Chromium --enable-logging=stderr log."""
    messages = [m.group(1) for m in map(CONSOLE.search, log.splitlines()) if m]
    errors = [m for m in messages if any(re.search(p, m) for p in ERROR_PATTERNS)]
    return errors, messages


def image_stats(png: Path) -> dict:
    """Distinct colours, standard deviation and saturated pixels (above the legend) of a PNG."""
    import numpy as np
    from matplotlib import image
    rgb = image.imread(str(png))[..., :3]
    if rgb.dtype != np.float32 and rgb.dtype != np.float64:
        rgb = rgb / 255.0
    h, w, _ = rgb.shape
    q = np.round(rgb * 255).astype(np.uint32)
    distinct = int(np.unique((q[..., 0] << 16) | (q[..., 1] << 8) | q[..., 2]).size)
    chroma = rgb.max(axis=-1) - rgb.min(axis=-1)
    saturated = int((chroma[: max(1, h - LEGEND_BAND_PX)] > 0.2).sum())
    return {"width": w, "height": h, "distinct_colours": distinct,
            "std": float(rgb.std()), "saturated_px": saturated}


def check(html: Path, screenshot: Path, *, browser: str, size=(1280, 800), wait_ms=4000,
          timeout=60.0, min_saturated=300, verbose=False) -> tuple[bool, list[str]]:
    """(passed, report lines)."""
    problems, notes = [], []
    if screenshot.exists():
        screenshot.unlink()
    dom, log = run_browser(browser, html, screenshot, size=size, wait_ms=wait_ms,
                           timeout=timeout)
    errors, messages = console_errors(log)
    problems += [f"console error: {e}" for e in errors]
    notes.append(f"{len(messages)} console messages, {len(errors)} errors")
    if verbose:
        notes += [f"  console: {m}" for m in messages]
    if not re.search(r"<canvas[^>]*data-engine=\"three\.js", dom):
        problems.append("no three.js <canvas> in the DOM: the Meshcat viewer did not start")
    if 'id="cdpr-legend"' not in dom:
        problems.append("no cdpr-legend in the DOM: not a cdpr_drake replay, or it did not load")
    if not screenshot.exists() or screenshot.stat().st_size == 0:
        problems.append("no screenshot written (see the browser log with --verbose)")
        if verbose:
            notes += [f"  log: {line}" for line in log.splitlines()[-30:]]
        return False, problems + notes
    stats = image_stats(screenshot)
    notes.append("screenshot {width}x{height}: {distinct_colours} distinct colours, std "
                 "{std:.3f}, {saturated_px} saturated pixels".format(**stats))
    if stats["distinct_colours"] < 50 or stats["std"] < 0.01:
        problems.append("the screenshot is blank (nearly one colour)")
    if stats["saturated_px"] < min_saturated:
        problems.append(f"only {stats['saturated_px']} saturated pixels (< {min_saturated}): "
                        "no cables or platform drawn (camera off the robot, or WebGL failed)")
    return not problems, problems + notes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("replay_html", type=Path)
    parser.add_argument("--screenshot", type=Path, help="where to keep the PNG (default: a "
                        "temporary file, deleted)")
    parser.add_argument("--browser", help=f"browser executable (default: first of {BROWSERS})")
    parser.add_argument("--wait-ms", type=int, default=4000,
                        help="longest wait for the page to load before the capture "
                        "(default 4000)")
    parser.add_argument("--timeout", type=float, default=60.0,
                        help="wall-clock limit of the browser run [s] (default 60)")
    parser.add_argument("--verbose", action="store_true", help="print every console message")
    args = parser.parse_args(argv)
    if not args.replay_html.is_file():
        print(f"check_replay: FAIL: {args.replay_html} is not a file")
        return 1
    browser = find_browser(args.browser)
    if browser is None:
        print("check_replay: cannot run: no Chromium found (Debian: apt-get install chromium)")
        return 2
    with tempfile.TemporaryDirectory(prefix="check_replay_") as tmp:
        shot = args.screenshot or Path(tmp) / "replay.png"
        shot.parent.mkdir(parents=True, exist_ok=True)
        try:
            passed, lines = check(args.replay_html, shot, browser=browser,
                                  wait_ms=args.wait_ms, timeout=args.timeout,
                                  verbose=args.verbose)
        except subprocess.TimeoutExpired:
            print(f"check_replay: FAIL: {browser} did not finish within {args.timeout:g} s")
            return 1
    print(f"check_replay: {'PASS' if passed else 'FAIL'}: {args.replay_html}"
          + (f" (screenshot {args.screenshot})" if args.screenshot else ""))
    for line in lines:
        print(f"  {line}")
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
