"""Browser tests: real headless Chromium (Debian's ``chromium``) driven by Playwright against a
live uvicorn server (and, for fits, a real Celery worker) on the session's test database,
signed in through the login page as the session's real users.

Every page's console errors and uncaught exceptions fail the test, unless the test declared
the exact HTTP error it provokes (Chromium logs each 4xx answer as a console error). Requests
to any other host are refused and fail the test. The pages run under their
Content-Security-Policy (no eval), so ``wait_for_function`` is given functions
(``"() => ..."``), never bare expressions. Screenshots go to ``artifacts/screenshots/``
(ignored by git, kept by CI as artefacts).
"""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import pytest

from tests.conftest import REPO_ROOT, Account
from tests.services import ApiServer, WorkerProcess, require

CHROMIUM = os.environ.get("CHROMIUM_PATH", "/usr/bin/chromium")
SCREENSHOTS = REPO_ROOT / "artifacts" / "screenshots"
WIDE = {"width": 1280, "height": 800}
NARROW = {"width": 390, "height": 844}


@pytest.fixture(scope="session")
def browser(tmp_path_factory) -> Iterator:
    require(Path(CHROMIUM).exists() or shutil.which("chromium") is not None,
            f"Chromium not found at {CHROMIUM} (apt-get install -y chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        require(False, "playwright is not installed (pip install -e '.[test]')")
        raise
    with sync_playwright() as playwright:
        # Never a downloaded browser: the system's Chromium. WebGL (scattergl) runs on
        # SwiftShader in headless mode.
        browser = playwright.chromium.launch(
            executable_path=CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium"),
            headless=True, args=["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
        yield browser
        browser.close()


@pytest.fixture(scope="session")
def live_server(migrated, accounts, tmp_path_factory) -> Iterator[ApiServer]:
    """The real app in a uvicorn process, on the tests' database and queue."""
    server = ApiServer(dict(os.environ), tmp_path_factory.mktemp("browser") / "api.log")
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="session")
def live_worker(migrated, tmp_path_factory) -> Iterator[WorkerProcess]:
    """A real Celery worker consuming the tests' queue (Redis in CI, else the filesystem broker)."""
    process = WorkerProcess(tmp_path_factory.mktemp("browser-worker") / "worker.log", "browser1@%h")
    try:
        process.wait_ready()
        yield process
    finally:
        process.stop()


@pytest.fixture
def api(live_server, accounts) -> Iterator[Callable[[str], httpx.Client]]:
    """api("staff") -> an httpx client on the live server with that user's real token."""
    clients: list[httpx.Client] = []

    def make(who: str = "staff") -> httpx.Client:
        client = httpx.Client(base_url=live_server.base_url + "/api/v1", headers=accounts[who].headers,
                              timeout=30)
        clients.append(client)
        return client

    yield make
    for client in clients:
        client.close()


@dataclass
class Console:
    """Console errors, page errors and off-site requests seen by one page."""

    errors: list[str] = field(default_factory=list)
    allowed: list[re.Pattern[str]] = field(default_factory=list)

    def allow_http(self, status: int, path_part: str) -> None:
        """Expect Chromium's 'Failed to load resource' line for this API answer."""
        self.allowed.append(re.compile(rf"status of {status} .*{re.escape(path_part)}|"
                                       rf"{re.escape(path_part)}.*status of {status}"))

    def unexpected(self) -> list[str]:
        return [e for e in self.errors if not any(p.search(e) for p in self.allowed)]


@dataclass
class BrowserPage:
    page: object
    console: Console
    base_url: str
    viewport: dict

    def goto(self, hash_path: str, state: str = "ready") -> None:
        self.page.goto(f"{self.base_url}/#{hash_path}")
        self.wait_state(state)

    def wait_state(self, state: str = "ready", timeout_ms: int = 20_000) -> None:
        """Wait until the page for the current address has finished loading (or failed, for
        'error'); the previous page's state does not count after a click that navigates."""
        self.page.wait_for_function(
            "(s) => { const p = document.querySelector('.page');"
            " return !!p && p.dataset.state === s && p.dataset.route === location.hash; }",
            arg=state, timeout=timeout_ms)

    def screenshot(self, name: str) -> Path:
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        path = SCREENSHOTS / f"{name}-{self.viewport['width']}x{self.viewport['height']}.png"
        self.page.screenshot(path=str(path), full_page=True)
        return path

    def plot_data(self, div_id: str) -> list[dict]:
        """The traces plotly holds for a graph div: name, x and y as plain lists."""
        return self.page.evaluate(
            """(id) => document.getElementById(id).data.map((t) => ({
                 name: t.name, type: t.type, x: Array.from(t.x ?? []), y: Array.from(t.y ?? []) }))""",
            div_id)

    def plot_shapes(self, div_id: str) -> list[dict]:
        """The layout shapes plotly holds for a graph div (type and extent in axis units)."""
        return self.page.evaluate(
            """(id) => (document.getElementById(id).layout.shapes ?? []).map((s) => ({
                 type: s.type, x0: s.x0, x1: s.x1, y0: s.y0, y1: s.y1 }))""",
            div_id)


@pytest.fixture
def open_page(browser, live_server, accounts) -> Iterator[Callable[..., BrowserPage]]:
    """open_page("staff", viewport) -> a page signed in through the login form as that user."""
    contexts = []
    consoles: list[Console] = []

    def make(who: str | None = "staff", viewport: dict = WIDE) -> BrowserPage:
        context = browser.new_context(viewport=viewport, base_url=live_server.base_url)
        contexts.append(context)
        console = Console()
        consoles.append(console)
        page = context.new_page()
        page.on("console", lambda m: console.errors.append(
            f"console.{m.type}: {m.text} @ {m.location.get('url')}") if m.type == "error" else None)
        page.on("pageerror", lambda exc: console.errors.append(f"uncaught: {exc}"))

        def guard(route) -> None:
            if route.request.url.startswith(live_server.base_url):
                route.continue_()
            else:
                console.errors.append(f"off-site request refused: {route.request.url}")
                route.abort()

        page.route("**/*", guard)
        browser_page = BrowserPage(page, console, live_server.base_url, viewport)
        if who is not None:
            sign_in(browser_page, accounts[who])
        return browser_page

    yield make
    for context in contexts:
        context.close()
    problems = [e for c in consoles for e in c.unexpected()]
    assert not problems, "console errors in the page:\n" + "\n".join(problems)


def sign_in(bp: BrowserPage, account: Account) -> None:
    bp.goto("/experiments", state="ready")  # not signed in: the router shows the login page
    assert bp.page.locator("h2").first.inner_text() == "Sign in"
    bp.page.get_by_label("E-mail").fill(account.email)
    bp.page.get_by_label("Password").fill(account.password)
    bp.page.get_by_role("button", name="Sign in").click()
    bp.page.wait_for_selector("#experiments", timeout=20_000)
    bp.wait_state("ready")
    assert account.email in bp.page.locator("#who").inner_text()
