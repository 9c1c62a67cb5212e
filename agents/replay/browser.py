"""Headless Chromium for the Web3D replay: its tests, its benchmark and its screenshots.

:func:`chromium` starts the system Chromium (Debian's ``chromium`` and ``chromium-driver``
packages) through selenium, headless with software WebGL, a fresh profile, and every network
connection blocked, so a page that tried to fetch anything would fail. :func:`open_replay`
loads a page from ``file://`` and waits for its player (``window.antmarchReplay.ready``).
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["CHROMEDRIVER", "CHROMIUM", "browser_missing", "chromium", "console_errors", "open_replay"]

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",  # software WebGL without a GPU
    "--hide-scrollbars",
)
_BLOCKED = ["http://*", "https://*", "ws://*", "wss://*", "ftp://*"]


def browser_missing() -> str | None:
    """Why the browser cannot start here (a sentence naming what to install), or None."""
    for path, package in ((CHROMIUM, "chromium"), (CHROMEDRIVER, "chromium-driver")):
        if not Path(path).exists():
            return f"{path} is missing: apt-get install -y {package}"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is missing: pip install 'antmarch[test]'"
    return None


@contextlib.contextmanager
def chromium(width: int = 1280, height: int = 800, timeout_s: float = 180.0) -> Iterator[Any]:
    """A selenium driver of headless Chromium, network blocked; quits and removes its profile after.

    ``timeout_s`` bounds a page load and a script (a 1000-agent page holds megabytes of data to parse).
    """
    why = browser_missing()
    if why is not None:
        raise RuntimeError(f"browser: {why}")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="antmarch-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        driver.set_page_load_timeout(timeout_s)
        driver.set_script_timeout(timeout_s)
        driver.execute_cdp_cmd("Network.enable", {})
        driver.execute_cdp_cmd("Network.setBlockedURLs", {"urls": _BLOCKED})
        driver.execute_cdp_cmd(
            "Network.emulateNetworkConditions",
            {"offline": True, "latency": 0, "downloadThroughput": -1, "uploadThroughput": -1},
        )
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def open_replay(driver: Any, page: str | Path, timeout_s: float = 60.0) -> None:
    """Load ``page`` from file:// and wait until its player is ready."""
    driver.get(Path(page).resolve().as_uri())
    end = time.monotonic() + timeout_s
    while not driver.execute_script("return !!(window.antmarchReplay && window.antmarchReplay.ready)"):
        if time.monotonic() > end:
            raise TimeoutError(f"page: {page} did not start its player within {timeout_s} s")
        time.sleep(0.1)


def console_errors(driver: Any) -> list[str]:
    """The console messages of level SEVERE since the last call."""
    return [e["message"] for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
