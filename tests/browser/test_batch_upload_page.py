"""Batch upload from the upload page (real Chromium against the real backend): three files,
one bad, shared metadata; the per-file table links to the created experiments."""

from __future__ import annotations

import pytest

from tests.browser.conftest import WIDE
from tests.synthetic import slim_tube_log

BAD_LOG = (b"Time (min),Inlet Pressure (psi),Outlet Pressure (psi)\n"
           b"0,1010,1000\n2,1011,1000\n4,abc,1000\n6,1013,1000\n")


def test_three_files_one_bad_each_reported_with_links(open_page, api) -> None:
    first, truth = slim_tube_log(n_points=50)
    second, _ = slim_tube_log(n_points=70, k_fin_ratio=0.5)
    bp = open_page("staff", WIDE)
    page = bp.page
    bp.goto("/upload")
    page.get_by_label("Several files with the same metadata (batch)").check()
    assert page.locator("#preview-button").is_hidden()
    assert page.locator("#save-button").inner_text() == "Upload the files"
    # No name: each file is named by its file name. Rate and viscosity for all three.
    page.get_by_label("Injection rate (cm³/h)").fill("60")
    page.get_by_label("Mixture viscosity (cP)").fill("1")
    page.get_by_label("Pressure log").set_input_files(files=[
        {"name": "batch-one.csv", "mimeType": "text/csv", "buffer": first},
        {"name": "batch-broken.csv", "mimeType": "text/csv", "buffer": BAD_LOG},
        {"name": "batch-two.csv", "mimeType": "text/csv", "buffer": second},
    ])
    assert "3 files chosen" in page.locator("#upload-status").inner_text()
    page.get_by_role("button", name="Upload the files").click()
    page.wait_for_selector("#batch-table")
    assert "3 files: 2 stored, 1 refused." in page.locator("#upload-status").inner_text()

    rows = page.locator("#batch-table tbody tr")
    assert rows.count() == 3
    assert [rows.nth(k).get_attribute("data-status") for k in range(3)] == ["201", "422", "201"]
    texts = rows.all_inner_texts()
    assert "batch-one.csv" in texts[0] and "stored (201)" in texts[0] and "50 points" in texts[0]
    assert "batch-broken.csv" in texts[1] and "refused (422)" in texts[1]
    assert "line 4" in texts[1] and "Inlet Pressure (psi)" in texts[1]
    assert "70 points" in texts[2]
    assert rows.nth(1).locator("a").count() == 0
    bp.screenshot("upload-batch-results")

    # The links are the stored experiments, named by their files, with the shared metadata.
    stored = {e["name"]: e for e in api("viewer").get("/experiments", params={"limit": 200}).json()["items"]}
    assert {"batch-one", "batch-two"} <= set(stored) and "batch-broken" not in stored
    links = [rows.nth(k).locator("a") for k in (0, 2)]
    assert [link.get_attribute("href") for link in links] == [
        f"#/experiments/{stored['batch-one']['id']}", f"#/experiments/{stored['batch-two']['id']}"]
    assert stored["batch-one"]["mean_rate_m3_s"] == pytest.approx(truth.rate_m3_s)
    links[1].click()
    bp.wait_state("ready")
    assert page.locator("h2").first.inner_text() == "batch-two"

    # The same three again: the two good ones are already stored, with links to them.
    bp.goto("/upload")
    page.get_by_label("Several files with the same metadata (batch)").check()
    page.get_by_label("Injection rate (cm³/h)").fill("60")
    page.get_by_label("Mixture viscosity (cP)").fill("1")
    page.get_by_label("Pressure log").set_input_files(files=[
        {"name": "again-one.csv", "mimeType": "text/csv", "buffer": first},
        {"name": "again-two.csv", "mimeType": "text/csv", "buffer": second}])
    page.get_by_role("button", name="Upload the files").click()
    page.wait_for_selector("#batch-table")
    again = page.locator("#batch-table tbody tr")
    assert [again.nth(k).get_attribute("data-status") for k in range(2)] == ["409", "409"]
    assert again.nth(0).locator("a").get_attribute("href") == f"#/experiments/{stored['batch-one']['id']}"
    assert "2 files: 0 stored, 2 already stored." in page.locator("#upload-status").inner_text()
