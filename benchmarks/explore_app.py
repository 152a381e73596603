"""How fast the explorer app (``agecharge-edu explore``) answers in a real browser.

    python benchmarks/explore_app.py [--repeats 3] [--intervals 50] [--chromium PATH]
        [--strategies cccv,mscc,offline-surrogate,closed-loop]

Starts the app on a free port, then, ``--repeats`` times, opens a fresh page in headless
Chromium (Playwright) and times the page load until the dashboard says ``ready``: a
kernel starts, builds the dashboard and runs its first closed loop at 90 min. On the
last page it then times, for each strategy of ``--strategies`` (selected first), changes
of the charge time to new values that are no sweep case (so each is computed), from the
key press until the new figure is decoded and painted (two animation frames after the
image decoded, with the summary showing the new charge). Each change is broken down:

- ``update``: :meth:`Explorer.update` in the kernel (the charge), and ``render``: the
  figure drawn and encoded, both from the status line's ``data-update-s`` and
  ``data-render-s``;
- ``transport``: the rest until the new image reached the page: the key press's message
  to the kernel, the widget messages back and their handling in the page (there is no
  debounce: a text box sends its value on Enter);
- ``paint``: from the new image's arrival to its decoding and painting.

Prints the medians and every run. The surrogate is identified (or loaded from the disk
cache) once before the timing. The machine's other load shows in every figure.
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

#: Armed before a key press: the times [ms] of the press, of the new image in the page,
#: of its decoding, of the painting after it, and of the new summary.
ARM = """() => {
  const t = window.agechargeTimes = {};
  const figure = () => document.querySelector('img.agecharge-figure, .agecharge-figure img');
  const box = document.querySelector('.agecharge-control-t_final_min input');
  box.addEventListener('keydown', e => { if (e.key === 'Enter') t.press = performance.now(); },
                       {capture: true, once: true});
  new MutationObserver((_, seen) => {
    seen.disconnect();
    t.image = performance.now();
    figure().decode().then(() => {
      t.decoded = performance.now();
      requestAnimationFrame(() => requestAnimationFrame(() => { t.painted = performance.now(); }));
    });
  }).observe(figure(), {attributes: true, attributeFilter: ['src']});
}"""

PHASES = ("update", "render", "transport", "paint", "total")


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


def summary_shows(page, text):
    page.wait_for_function(
        "s => document.querySelector('.agecharge-summary').innerText.includes(s)",
        arg=text,
        timeout=300_000,
    )


def change(page, minutes) -> dict:
    """One charge-time change, timed from the key press to the painted figure [s]."""
    page.evaluate(ARM)
    box = page.locator(".agecharge-control-t_final_min input")
    box.fill(f"{minutes:g}")
    box.press("Enter")
    summary_shows(page, f"at {minutes:g} min")
    page.wait_for_function("() => window.agechargeTimes.painted", timeout=300_000)
    t = page.evaluate("window.agechargeTimes")
    status = page.wait_for_selector(".agecharge-status [data-update-s]", timeout=60_000)
    update = float(status.get_attribute("data-update-s"))
    render = float(status.get_attribute("data-render-s"))
    arrived, total = (t["image"] - t["press"]) / 1e3, (t["painted"] - t["press"]) / 1e3
    return {
        "update": update,
        "render": render,
        "transport": arrived - update - render,
        "paint": total - arrived,
        "total": total,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--intervals", type=int, default=50)
    parser.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    parser.add_argument("--strategies", default="cccv,mscc,offline-surrogate,closed-loop")
    args = parser.parse_args()
    Explorer(DFN()).surrogate("SOC-scheduled")  # on disk before the timing
    proc, url = start(args.intervals)
    loads, changes = [], {name: [] for name in args.strategies.split(",")}
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=args.chromium, args=ARGS)
            page = None
            for _ in range(args.repeats):
                if page is not None:
                    page.close()
                page = browser.new_page(viewport={"width": 1300, "height": 1000})
                start_s = time.perf_counter()
                page.goto(url)
                page.wait_for_selector(".agecharge-status [data-state=ready]", timeout=300_000)
                loads.append(time.perf_counter() - start_s)
            for j, strategy in enumerate(changes):
                page.locator(".agecharge-control-strategy select").select_option(strategy)
                summary_shows(page, f"{strategy} at ")
                for k in range(args.repeats):
                    minutes = 100.5 + 5 * k + j  # new each time, and no sweep case
                    changes[strategy].append(change(page, minutes))
            page.close()
            browser.close()
    finally:
        proc.terminate()
        proc.wait(30)
    print(f"explorer app, {args.intervals} intervals ({args.repeats} runs each)")
    print(
        f"  page load to ready: median {statistics.median(loads):5.1f} s  "
        f"({', '.join(f'{x:.1f}' for x in loads)})"
    )
    print("  charge-time change, key press to painted figure, medians [s]:")
    print(f"    {'strategy':18s}" + "".join(f"{name:>10s}" for name in PHASES))
    for strategy, runs in changes.items():
        medians = [statistics.median(run[name] for run in runs) for name in PHASES]
        print(f"    {strategy:18s}" + "".join(f"{m:10.3f}" for m in medians))
    print("  every run's total [s]:")
    for strategy, runs in changes.items():
        print(f"    {strategy:18s}" + ", ".join(f"{run['total']:.2f}" for run in runs))


if __name__ == "__main__":
    main()
