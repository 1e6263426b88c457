"""How fast the experiment page plots a 100,000-point curve, in real headless Chromium.

    python bench/bench_frontend.py          # SQLite in a temp dir, Debian's /usr/bin/chromium

Uploads a 100,000-row synthetic log through the API, signs in through the login page and
opens the experiment page three times. Prints, per load: the plot time (Plotly.react of the
WebGL trace until two frames later, measured in the page with performance.now()), the
whole page load (navigation to 'ready': API calls, JSON parsing, both plots), and the
redraw time when switching to pore volumes injected and to K in mD. Target: plot < 2 s.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from tests.services import ApiServer, run_cli  # noqa: E402
from tests.synthetic import metadata_for, slim_tube_log  # noqa: E402

CHROMIUM = os.environ.get("CHROMIUM_PATH", "/usr/bin/chromium")
N_POINTS = 100_000
EMAIL, PASSWORD = "bench@lab.example", "benchmarking-passphrase"


def main() -> None:
    from playwright.sync_api import sync_playwright

    data_dir = Path(tempfile.mkdtemp(prefix="slimtube-bench-frontend-"))
    env = dict(os.environ, DATA_DIR=str(data_dir))
    env.pop("DATABASE_URL", None)
    run_cli(env, "users", "create", "--email", EMAIL, "--role", "staff", "--password-stdin",
            stdin=PASSWORD + "\n")
    token = run_cli(env, "tokens", "create", "--email", EMAIL, "--name", "bench").strip()
    server = ApiServer(env, data_dir / "api.log")
    try:
        raw, truth = slim_tube_log(n_points=N_POINTS, step_min=0.05, noise=0.002)
        with httpx.Client(base_url=server.base_url + "/api/v1", timeout=120,
                          headers={"Authorization": f"Bearer {token}"}) as client:
            response = client.post("/experiments", files={"file": ("big.csv", raw, "text/csv")},
                                   data={"metadata": json.dumps(metadata_for(truth, "100k points"))})
            response.raise_for_status()
            experiment_id = response.json()["id"]
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=CHROMIUM, headless=True,
                args=["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            errors: list[str] = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.goto(f"{server.base_url}/#/login")
            page.get_by_label("E-mail").fill(EMAIL)
            page.get_by_label("Password").fill(PASSWORD)
            page.get_by_role("button", name="Sign in").click()
            page.wait_for_selector("#experiments")
            rows = []
            for _ in range(3):
                start = time.perf_counter()
                page.goto(f"{server.base_url}/#/experiments/{experiment_id}")
                page.reload()
                page.wait_for_selector(".page[data-state='ready'] #main-plot", timeout=60_000)
                load_s = time.perf_counter() - start
                plot_ms = float(page.get_attribute("#main-plot", "data-plot-ms"))
                n = page.evaluate("document.getElementById('main-plot').data[0].x.length")
                assert n == N_POINTS, n
                page.get_by_label("pore volumes injected").check()
                page.wait_for_function("document.getElementById('main-plot').dataset.plotted === '2'")
                pvi_ms = float(page.get_attribute("#main-plot", "data-plot-ms"))
                page.get_by_label("K (mD)").check()
                page.wait_for_function("document.getElementById('main-plot').dataset.plotted === '3'")
                k_ms = float(page.get_attribute("#main-plot", "data-plot-ms"))
                rows.append((plot_ms, load_s, pvi_ms, k_ms))
                print(f"plot {plot_ms:7.0f} ms   page ready {load_s:5.2f} s   "
                      f"switch to PVI {pvi_ms:6.0f} ms   switch to K (mD) {k_ms:6.0f} ms")
            browser.close()
        print(f"\n{N_POINTS} points, Chromium headless (SwiftShader WebGL), 1280x800: median plot "
              f"{statistics.median(r[0] for r in rows):.0f} ms, median page ready "
              f"{statistics.median(r[1] for r in rows):.2f} s (target: plot < 2000 ms)")
        if errors:
            print("console errors:", *errors, sep="\n  ")
            sys.exit(1)
    finally:
        server.stop()


if __name__ == "__main__":
    main()
