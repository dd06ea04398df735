"""The MLflow UI as a comparison tool, in a real browser: Debian's chromium (driven by
selenium) on a real `mlflow server` over a store filled by real smoke runs. The test finds
one suite's runs by a tag filter, the methods side by side per task in the compare view,
and a task run's episode videos and tactile strips.

Set UI_SCREENSHOTS=<dir> to keep the screenshots (the compare view is the one in the docs).
"""

from __future__ import annotations

import json
import os
import shutil
import time
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

from tests.harness_cli import harness
from tests.mlflow_server import free_port, serve, stop

CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")
# `make install` installs the browser as root (CI's case); elsewhere a missing one skips
pytestmark = [pytest.mark.slow, pytest.mark.skipif(
    (CHROMIUM is None or DRIVER is None) and os.geteuid() != 0,
    reason="no chromium/chromedriver (scripts/install-browser.sh installs them as root)")]


@pytest.fixture()
def store(tmp_path: Path) -> Path:
    out = tmp_path / "out"
    for method, videos in (("reference", 1), ("expert", 0)):  # the test opens the first's
        res = harness("run", f"method={method}", "protocol=smoke", "tasks=[lift_can]",
                      "episodes=2", f"videos={videos}", "executor=serial",
                      f"output_dir={out}", f"run_name={method}_smoke", cwd=tmp_path)
        assert res.returncode == 0, res.stderr
    return out


@pytest.fixture()
def server(store: Path, tmp_path: Path):
    proc = serve(f"sqlite:///{store / 'mlflow.db'}", port := free_port(),
                 tmp_path / "mlflow_server.log")
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        stop(proc)


@pytest.fixture()
def browser():
    assert CHROMIUM and DRIVER, "chromium/chromedriver missing: run scripts/install-browser.sh"
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                "--disable-gpu", "--window-size=1600,1000"):
        options.add_argument(arg)  # --no-sandbox: CI runs as root
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    yield driver
    driver.quit()


def page_with(driver, url: str, needles: list[str], timeout: float = 60.0) -> str:
    """The page's visible text once every needle is on it (the UI renders after load)."""
    driver.get(url)
    return until_text(driver, needles, timeout)


def until_text(driver, needles: list[str], timeout: float = 60.0) -> str:
    url = driver.current_url
    deadline = time.monotonic() + timeout
    text = ""
    while time.monotonic() < deadline:
        text = driver.find_element("tag name", "body").text
        if all(n in text for n in needles):
            return text
        time.sleep(0.5)
    raise AssertionError(f"{url}: {[n for n in needles if n not in text]} never appeared; "
                         f"page: {text[:1500]}")


def shoot(driver, name: str, tmp_path: Path) -> None:
    folder = Path(os.environ.get("UI_SCREENSHOTS") or tmp_path)
    folder.mkdir(parents=True, exist_ok=True)
    driver.save_screenshot(str(folder / f"{name}.png"))


def test_the_ui_filters_a_suite_compares_methods_per_task_and_shows_videos(
        store, server, browser, tmp_path):
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{store / 'mlflow.db'}")
    exp = client.get_experiment_by_name("univtac").experiment_id
    runs = {r.info.run_name: r for r in client.search_runs([exp])}
    parents = [runs["reference_smoke"].info.run_id, runs["expert_smoke"].info.run_id]

    # one method's runs of the suite, by a tag filter in the runs table
    filt = urllib.parse.quote("tags.method = 'expert' and tags.suite = 'univtac'")
    text = page_with(browser, f"{server}/#/experiments/{exp}/runs?searchFilter={filt}",
                     ["expert_smoke"])
    assert "reference_smoke" not in text
    shoot(browser, "runs_filtered", tmp_path)

    # the two methods side by side, per task and overall
    ids = urllib.parse.quote(json.dumps(parents))
    text = page_with(browser, f"{server}/#/compare-runs?runs={ids}&experiments="
                     f"{urllib.parse.quote(json.dumps([exp]))}",
                     ["Comparing 2 Runs", "reference_smoke", "expert_smoke",
                      "eval/lift_can/success_rate", "eval/mean_success_rate"])
    assert "method.name" in text
    metric = browser.find_elements("xpath", "//*[text()='eval/mean_success_rate']")[-1]
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'});", metric)
    time.sleep(1)
    shoot(browser, "compare_methods", tmp_path)  # the metrics table: per task, side by side

    # a task run's artifacts: the episode table, and the videos with their tactile strips
    child = runs["reference_smoke__lift_can"].info.run_id
    page_with(browser, f"{server}/#/experiments/{exp}/runs/{child}/artifacts",
              ["episodes.json", "videos"])
    made = json.loads((store / "reference_smoke" / "summary.json").read_text())["videos"]
    first = f"{made['lift_can'][0]['index']:04d}_{made['lift_can'][0]['outcome']}"
    browser.find_element("xpath", "//*[text()='videos']").click()  # open the folder
    until_text(browser, [f"{first}.mp4", f"{first}_tactile.png"])
    browser.find_element("xpath", f"//*[text()='{first}_tactile.png']").click()  # preview
    time.sleep(2)
    shoot(browser, "task_run_videos", tmp_path)
