"""How fast the explorer app (``agecharge-edu explore``) answers in a real browser.

    python benchmarks/explore_app.py [--repeats 3] [--intervals 50] [--chromium PATH]

Starts the app on a free port, then, ``--repeats`` times, opens a fresh page in headless
Chromium (Playwright) and times (1) the page load until the dashboard says ``ready``: a
kernel starts, builds the dashboard and runs its first closed loop at 90 min; (2) a
change of the charge time to a new value, from the key press until the summary shows the
new charge. Prints the medians and every run. The surrogate is identified (or loaded
from the disk cache) once before the timing.
"""

import argparse
import shutil
import socket
import statistics
import subprocess
import sys
import time

from playwright.sync_api import sync_playwright

from agecharge_edu.course.explorer import Explorer
from agecharge_edu.plant.dfn import DFN

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--no-first-run"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(intervals):
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "agecharge_edu.cli", "explore", "--port", str(port)]
        + ["--no-browser", "--intervals", str(intervals)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    for line in proc.stdout:
        if "serving at " in line:
            url = line.split("serving at ", 1)[1].split()[0]
            break
    else:
        raise RuntimeError("agecharge-edu explore did not start")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return proc, url
        except OSError:
            time.sleep(0.1)
    raise RuntimeError(f"nothing listens on port {port}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--intervals", type=int, default=50)
    parser.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    args = parser.parse_args()
    Explorer(DFN()).surrogate("paper (eq. 24)")  # on disk before the timing
    proc, url = start(args.intervals)
    loads, changes = [], []
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=args.chromium, args=ARGS)
            for k in range(args.repeats):
                page = browser.new_page()
                start_s = time.perf_counter()
                page.goto(url)
                page.wait_for_selector(".agecharge-status [data-state=ready]", timeout=300_000)
                loads.append(time.perf_counter() - start_s)
                minutes = 100 + 5 * k  # a new setting each run: computed, not from memory
                box = page.locator(".agecharge-control-t_final_min input")
                box.fill(str(minutes))
                start_s = time.perf_counter()
                box.press("Enter")
                page.wait_for_function(
                    "m => document.querySelector('.agecharge-summary').innerText"
                    ".includes(`at ${m} min`)",
                    arg=minutes,
                    timeout=300_000,
                )
                changes.append(time.perf_counter() - start_s)
                page.close()
            browser.close()
    finally:
        proc.terminate()
        proc.wait(30)
    print(f"explorer app, {args.intervals} intervals, closed loop ({args.repeats} runs)")
    print(
        f"  page load to ready:          median {statistics.median(loads):5.1f} s  "
        f"({', '.join(f'{x:.1f}' for x in loads)})"
    )
    print(
        f"  charge-time change redrawn:  median {statistics.median(changes):5.1f} s  "
        f"({', '.join(f'{x:.1f}' for x in changes)})"
    )


if __name__ == "__main__":
    main()
