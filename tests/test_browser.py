"""The course site and the explorer app in a real browser: headless Chromium driven by
Playwright. The site is opened from disk with the network off (an offline context that
also refuses every request that is not a local file); the app is the
``agecharge-edu explore`` command, started here on a free port.

Without Chromium they skip, unless ``AGECHARGE_REQUIRE_BROWSER=1`` (``.ci/run`` sets it
once it has installed Chromium), which makes a missing browser an error.
Set ``AGECHARGE_SCREENSHOTS=DIR`` to keep the screenshots these tests take (the README's
``figures/screenshots/`` are made that way).
"""

import json
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

REPO = pathlib.Path(__file__).parents[1]
CHROMIUM = next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None
)
try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover - the test extra installs it
    sync_playwright = None

if (CHROMIUM is None or sync_playwright is None) and os.environ.get(
    "AGECHARGE_REQUIRE_BROWSER"
) == "1":  # .ci/run sets it: in CI these tests run, they do not skip
    raise RuntimeError("AGECHARGE_REQUIRE_BROWSER=1, but Chromium or Playwright is missing")

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        CHROMIUM is None or sync_playwright is None,
        reason="browser tests need Chromium (apt-get install chromium) and Playwright "
        "(pip install playwright); .ci/run installs both",
    ),
]

#: Chromium's flags for a closed network (no background connections) as root.
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
]
LECTURE_PAGES = sorted(p.stem + ".html" for p in (REPO / "lectures").glob("[0-9][0-9]-*.ipynb"))
#: The API reference's pages checked here: its index and two modules with math.
API_PAGES = [
    "api/index.html",
    "api/generated/agecharge_edu.charging.problem.html",
    "api/generated/agecharge_edu.surrogate.model.html",
]


def keep_screenshot(path: pathlib.Path):
    folder = os.environ.get("AGECHARGE_SCREENSHOTS")
    if folder:
        pathlib.Path(folder).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, pathlib.Path(folder) / path.name)


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield chromium
        chromium.close()


@pytest.fixture()
def offline(browser):
    """A page with the network off; ``requested`` lists what it tried to fetch."""
    context = browser.new_context(offline=True, viewport={"width": 1280, "height": 900})
    requested = []

    def route(r):
        if r.request.url.startswith("file://"):
            r.continue_()
        else:
            requested.append(r.request.url)
            r.abort()

    context.route("**/*", route)
    yield context.new_page(), requested
    context.close()


def open_page(page, site, name):
    page.goto((site / name).as_uri())
    if name != "index.html":
        page.wait_for_selector("body[data-math=typeset]", timeout=60_000)


# ----------------------------------------------------------------------------
# the course site


@pytest.mark.parametrize("name", LECTURE_PAGES)
def test_every_page_typesets_its_math_and_shows_its_figures_offline(name, course_site, offline):
    page, requested = offline
    open_page(page, course_site, name)
    formulas = page.locator('script[type^="math/tex"]').count()
    assert formulas > 0, f"{name} has no math"
    # every formula has its typeset frame, none is an error or left as source
    assert page.locator("span.MathJax").count() == formulas
    assert page.locator(".MathJax .merror, .MathJax .noError, .MathJax_Error").count() == 0
    text = page.inner_text("body")
    for raw in ("$$", "\\frac", "\\begin{", "\\partial"):
        assert raw not in text, f"{name} shows raw TeX {raw!r}"
    images = page.locator(".jp-OutputArea-output img")
    widths = [images.nth(i).evaluate("img => img.naturalWidth") for i in range(images.count())]
    assert widths and min(widths) > 100, f"{name}: figures {widths}"
    if name.startswith("01-"):  # its four figures, drawn with MPLBACKEND=Agg set
        assert len(widths) >= 4
    assert requested == [], f"{name} asked the network for {requested}"


def test_the_index_lists_every_lecture_with_its_sections_and_time(course_site, offline):
    page, requested = offline
    open_page(page, course_site, "index.html")
    record = json.loads((course_site / "course.json").read_text())
    assert [r["page"] for r in record] == LECTURE_PAGES
    rows = page.locator("table.course-lectures tr")
    assert rows.count() == len(LECTURE_PAGES) + 1  # and the header
    for i, r in enumerate(record, start=1):
        cells = rows.nth(i).locator("td")
        assert cells.nth(1).locator("a").get_attribute("href") == r["page"]
        assert cells.nth(2).inner_text() == r["sections"]
        assert cells.nth(3).inner_text() == f"{r['seconds']:.0f} s"
    sections = [r["sections"] for r in record]
    assert sections[0] == "§2.1" and sections[-1] == "beyond the paper"
    assert "Ageing-aware fast charging" in page.locator("h1").inner_text()
    assert requested == []


def test_the_navigation_links_resolve_and_lead_through_the_course(course_site, offline):
    page, _ = offline
    for i, name in enumerate(LECTURE_PAGES):
        open_page(page, course_site, name)
        for nav in (page.locator("nav.course-nav").first, page.locator("nav.course-nav").last):
            links = {
                a.get_attribute("rel"): a.get_attribute("href") for a in nav.locator("a").all()
            }
            expected = {"contents": "index.html"}
            if i > 0:
                expected["prev"] = LECTURE_PAGES[i - 1]
            if i + 1 < len(LECTURE_PAGES):
                expected["next"] = LECTURE_PAGES[i + 1]
            assert links == expected, name
            assert all((course_site / href).is_file() for href in links.values())
    # and a reader can click through: index, the first lecture, next to the last, contents
    open_page(page, course_site, "index.html")
    page.locator("table.course-lectures a").first.click()
    page.wait_for_url(f"**/{LECTURE_PAGES[0]}")
    for name in LECTURE_PAGES[1:]:
        page.locator("nav.course-nav a[rel=next]").first.click()
        page.wait_for_url(f"**/{name}")
    page.locator("nav.course-nav a[rel=contents]").last.click()
    page.wait_for_url("**/index.html")


def test_lecture_08_shows_the_dashboard_as_the_build_left_it(course_site, offline, tmp_path):
    page, _ = offline
    open_page(page, course_site, "08-explore-then-break-it.html")
    dashboard = page.locator(".agecharge-dashboard")
    assert dashboard.count() == 1
    figure = dashboard.locator("img.agecharge-figure")
    assert figure.evaluate("img => img.naturalWidth") >= 1000
    # the lecture's last change puts the offline plan's charge time back to 90 min, from memory
    summary = dashboard.locator(".agecharge-summary").inner_text()
    assert summary.startswith("offline-surrogate at 90 min: Q_l = ") and "memory" in summary
    assert dashboard.locator("[data-state=ready]").count() == 1
    shot = tmp_path / "course-page.png"
    open_page(page, course_site, "04-state-observer.html")
    page.screenshot(path=str(shot))
    keep_screenshot(shot)


# ----------------------------------------------------------------------------
# the API reference, part of the course site


@pytest.mark.parametrize("name", API_PAGES)
def test_the_api_pages_typeset_their_math_offline(name, course_site, offline, tmp_path):
    page, requested = offline
    open_page(page, course_site, name)  # MathJax ran: every page loads it
    formulas = page.locator('script[type^="math/tex"]').count()
    if name != "api/index.html":
        assert formulas >= 2, f"{name} has no math"
    assert page.locator("span.MathJax").count() == formulas
    assert page.locator(".MathJax .merror, .MathJax .noError, .MathJax_Error").count() == 0
    text = page.inner_text("article")
    for raw in ("\\(", "\\[", "\\sum", "\\exp", "\\alpha"):
        assert raw not in text, f"{name} shows raw TeX {raw!r}"
    assert page.locator("h1").first.inner_text().startswith("agecharge")
    assert requested == [], f"{name} asked the network for {requested}"
    if name.endswith("problem.html"):
        assert page.locator("#agecharge_edu\\.charging\\.problem\\.ChargingProblem").count() == 1
        shot = tmp_path / "api-page.png"
        page.screenshot(path=str(shot))
        keep_screenshot(shot)


def test_the_course_and_the_api_reference_link_to_each_other(course_site, offline):
    page, requested = offline
    open_page(page, course_site, "index.html")
    page.get_by_role("link", name="API reference").click()
    page.wait_for_url("**/api/index.html")
    page.wait_for_selector("body[data-math=typeset]", timeout=60_000)
    # from the reference's index into a module, and back to the course from its sidebar
    page.locator("article a[href^='generated/agecharge_edu.html']").first.click()
    page.wait_for_url("**/api/generated/agecharge_edu.html*")
    page.locator("article a[href^='agecharge_edu.charging.html']").first.click()
    page.wait_for_url("**/api/generated/agecharge_edu.charging.html*")
    assert "agecharge_edu.charging" in page.locator("h1").first.inner_text()
    page.locator(".sidebar-course a[rel=contents]").click()
    page.wait_for_url(f"{(course_site / 'index.html').as_uri()}")
    # and from the reference's index, its "back to the course" link
    open_page(page, course_site, "api/index.html")
    page.get_by_role("link", name="back to the course").click()
    page.wait_for_url(f"{(course_site / 'index.html').as_uri()}")
    assert requested == []


# ----------------------------------------------------------------------------
# the explorer app


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def children(pid: int) -> set:
    """The processes whose parent is ``pid`` (Linux's /proc)."""
    found = set()
    for stat in pathlib.Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.add(int(stat.parent.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


class Server:
    """``agecharge-edu explore`` in a child process, its output read line by line."""

    def __init__(self, *args):
        self.port = free_port()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "agecharge_edu.cli", "explore", "--port", str(self.port)]
            + ["--no-browser", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self.output = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()
        self.url = None

    def _read(self):
        for line in self.proc.stdout:
            self.output.append(line)

    def wait_listening(self, timeout=60.0):
        """Wait for the URL line and for the port to accept connections."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, "".join(self.output)
            lines = [x for x in self.output if "serving at " in x]
            if lines:
                self.url = lines[0].split("serving at ", 1)[1].split()[0]
                try:
                    socket.create_connection(("127.0.0.1", self.port), timeout=1).close()
                    return
                except OSError:
                    pass
            time.sleep(0.2)
        raise AssertionError(f"no server on port {self.port}: {''.join(self.output)}")

    def stop(self, sig=signal.SIGTERM, timeout=30.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        code = self.proc.wait(timeout)
        self.reader.join(timeout)  # all of its output read
        return code


@pytest.fixture(scope="module")
def app(surrogate_cache, scheduled):  # identified here first: the server finds it cached
    # no AGECHARGE_FIGURES: the command finds the sweep's table from where it runs
    server = Server("--intervals", "10")
    server.wait_listening()
    yield server
    server.stop()


@pytest.fixture()
def app_page(browser, app):
    context = browser.new_context(viewport={"width": 1300, "height": 1000})
    page = context.new_page()
    page.goto(app.url)
    page.wait_for_selector(".agecharge-status [data-state=ready]", timeout=180_000)
    yield page
    context.close()


def figure_src(page):
    return page.locator("img.agecharge-figure, .agecharge-figure img").first.get_attribute("src")


def set_charge_time(page, minutes):
    box = page.locator(".agecharge-control-t_final_min input")
    box.fill(str(minutes))
    box.press("Enter")


def test_the_app_prints_its_url_and_listens_on_loopback_only(app):
    assert app.url.startswith(f"http://127.0.0.1:{app.port}/?token="), app.output
    listening = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not pathlib.Path(table).exists():
            continue
        for row in pathlib.Path(table).read_text().splitlines()[1:]:
            local, state = row.split()[1], row.split()[3]
            if state == "0A" and int(local.rsplit(":", 1)[1], 16) == app.port:
                listening.append(local)
    if not listening:
        pytest.skip("no /proc/net/tcp to read the listening addresses from")
    assert listening == [f"0100007F:{app.port:04X}"]  # 127.0.0.1, no other address, no IPv6


def test_the_app_refuses_requests_without_its_token_or_from_another_host(app):
    import http.client

    def get(path, host=None):
        connection = http.client.HTTPConnection("127.0.0.1", app.port, timeout=60)
        connection.request("GET", path, headers={"Host": host} if host else {})
        answer = connection.getresponse()
        connection.close()
        return answer.status, answer.getheader("Location") or ""

    token = app.url.split("token=", 1)[1]
    for path in ("/", "/?token=wrong", f"/api/kernels/{'0' * 32}"):
        code, location = get(path)  # sent to the login page, nothing served or run
        assert code == 302 and "/login" in location, (path, code, location)
    # DNS rebinding: a page of another site whose name now resolves to 127.0.0.1
    assert get(f"/?token={token}", host=f"evil.example:{app.port}")[0] == 403


def test_a_control_change_redraws_the_figure_and_the_summary(app_page, tmp_path):
    page = app_page
    before, src = page.inner_text(".agecharge-summary"), figure_src(page)
    assert before.startswith("closed-loop (disturbance observer) at 90 min: Q_l = ")
    page.evaluate(
        """() => {
        window.statesSeen = [];
        const status = document.querySelector('.agecharge-status');
        new MutationObserver(() => {
          const s = status.querySelector('[data-state]');
          if (s) window.statesSeen.push(s.dataset.state);
        }).observe(status, {subtree: true, childList: true, characterData: true});
    }"""
    )
    set_charge_time(page, 120)
    page.wait_for_function(
        "() => document.querySelector('.agecharge-summary').innerText.includes('at 120 min')",
        timeout=120_000,
    )
    page.wait_for_selector(".agecharge-status [data-state=ready]")
    assert "computing" in page.evaluate("window.statesSeen")  # shown while it ran
    after = page.inner_text(".agecharge-summary")
    assert after != before and after.startswith(
        "closed-loop (disturbance observer) at 120 min: Q_l = "
    )
    assert figure_src(page) != src
    shot = tmp_path / "explorer-app.png"
    page.screenshot(path=str(shot))
    keep_screenshot(shot)


def test_a_bad_setting_shows_its_error_and_the_server_keeps_going(app_page):
    page = app_page
    set_charge_time(page, 10)
    error = page.wait_for_selector(".agecharge-status [data-state=error]", timeout=60_000)
    assert "t_final_min must be a number in [30.0, 240.0], got 10.0" in error.inner_text()
    set_charge_time(page, 100)
    page.wait_for_function(
        "() => document.querySelector('.agecharge-summary').innerText.includes('at 100 min')",
        timeout=120_000,
    )
    page.wait_for_selector(".agecharge-status [data-state=ready]", timeout=60_000)
    assert "t_final_min must be" not in page.inner_text(".agecharge-status")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "Ctrl-C"])
def test_the_app_stops_cleanly_with_its_kernels_on_a_signal(
    sig, browser, surrogate_cache, scheduled
):
    server = Server("--intervals", "10")
    server.wait_listening()
    context = browser.new_context()
    page = context.new_page()
    page.goto(server.url)  # a page: a kernel
    page.wait_for_selector(".agecharge-status [data-state=ready]", timeout=180_000)
    kernels = children(server.proc.pid)
    assert kernels, "the page started no kernel"
    code = server.stop(sig)
    context.close()
    assert code == 0, "".join(server.output)
    assert "agecharge-edu explore: stopped" in "".join(server.output)
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", server.port), timeout=1).close()
    deadline = time.monotonic() + 10
    while any(alive(pid) for pid in kernels) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(alive(pid) for pid in kernels), "a kernel outlived the server"
