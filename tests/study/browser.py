"""Headless Chromium for report tests (Debian's ``chromium`` and ``chromium-driver``, driven with
selenium): no background networking, every host name resolving to nothing, no sandbox when run as
root. Skips when any of them is missing, unless ``REACT_REQUIRE_BROWSER=1`` (``.ci/run`` sets it),
which turns the skip into a failure."""
from __future__ import annotations

import contextlib
import os
import shutil

import pytest

CHROMIUM_ARGS = [
    "--headless=new", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-default-apps", "--disable-extensions", "--metrics-recording-only",
    "--host-resolver-rules=MAP * ~NOTFOUND",  # any host name: not found
]


def _missing(what: str):
    if os.environ.get("REACT_REQUIRE_BROWSER") == "1":
        pytest.fail(f"{what} is required here (REACT_REQUIRE_BROWSER=1)")
    pytest.skip(f"{what} is not installed")


@contextlib.contextmanager
def open_page(url: str, timeout_s: float = 60.0):
    """A Chrome WebDriver on ``url`` (browser console logged), quit on exit."""
    try:
        from selenium import webdriver  # noqa: PLC0415
        from selenium.webdriver.chrome.service import Service  # noqa: PLC0415
    except ImportError:
        _missing("selenium")
    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_path = shutil.which("chromedriver")
    if not binary or not driver_path:
        _missing("Chromium with its driver (Debian: chromium, chromium-driver)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = binary
    for arg in CHROMIUM_ARGS + (["--no-sandbox"] if os.geteuid() == 0 else []):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=opts)
    try:
        driver.set_page_load_timeout(timeout_s)
        driver.get(url)
        yield driver
    finally:
        driver.quit()
