"""Helpers of the viewer tests: a real headless Chromium (Debian's chromium + chromedriver) via selenium."""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

KEY_STORE = "delineate.apiKey"


def chromium_paths() -> tuple[str, str]:
    """The browser and its driver; a failure (never a skip) when they are missing."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if browser is None or driver is None:
        pytest.fail("the viewer tests need Chromium and its WebDriver: "
                    "scripts/system-packages.sh installs them (make test runs it)")
    return browser, driver


def start_chromium(download_dir: Path, *, size: tuple[int, int] = (1400, 900)) -> Any:
    """A headless Chromium that works on a closed network (no background requests) and keeps its logs."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    browser, driver = chromium_paths()
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run",
                "--disable-dev-shm-usage", f"--window-size={size[0]},{size[1]}",
                f"--user-data-dir={tempfile.mkdtemp(prefix='delineate-chromium-')}"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    options.add_experimental_option("prefs", {"download.default_directory": str(download_dir),
                                              "download.prompt_for_download": False})
    chrome = webdriver.Chrome(options=options, service=Service(driver))
    chrome.set_script_timeout(60)
    chrome.execute_cdp_cmd("Browser.setDownloadBehavior",
                           {"behavior": "allow", "downloadPath": str(download_dir)})
    return chrome


def until(check: Callable[[], Any], *, timeout: float = 60, what: str = "the condition") -> Any:
    """Poll `check()` until it returns something truthy; that value."""
    deadline = time.monotonic() + timeout
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} did not happen within {timeout} s")
        time.sleep(0.1)


def open_viewer(chrome: Any, base: str, key: str | None) -> None:
    """Open ``/viewer`` with `key` already in the page's storage, and wait for its first job list."""
    chrome.get(f"{base}/viewer/static/viewer.css")  # same origin, no script: set the key first
    if key is None:
        chrome.execute_script("localStorage.removeItem(arguments[0])", KEY_STORE)
    else:
        chrome.execute_script("localStorage.setItem(arguments[0], arguments[1])", KEY_STORE, key)
    chrome.get_log("browser")  # drop what earlier pages logged
    chrome.get(f"{base}/viewer")
    until(lambda: chrome.execute_script("return document.body.dataset.started === '1'"),
          timeout=20, what="the first job list")


def console_errors(chrome: Any) -> list[dict[str, Any]]:
    """The browser log's errors since the last read.

    The stylesheet :func:`open_viewer` sets the key on has no icon link, so Chrome asks for
    ``/favicon.ico`` (404), at a moment of its own; the viewer's page declares its icon and
    asks for none, so that one request is not the page's error.
    """
    return [e for e in chrome.get_log("browser")
            if e["level"] == "SEVERE" and "/favicon.ico - " not in e["message"]]


def open_job(chrome: Any, job_id: str) -> None:
    """Click a job in the list and wait until its layers are drawn."""
    until(lambda: chrome.execute_script(
        "const li = document.querySelector(`li[data-job-id='${arguments[0]}']`);"
        "return li !== null && li.classList.contains('openable');", job_id), what=f"job {job_id} in the list")
    chrome.find_element("css selector", f"li[data-job-id='{job_id}']").click()
    until(lambda: chrome.execute_script("return document.body.dataset.ready") == job_id,
          what=f"job {job_id} drawn")
