"""The replay page in a real browser: headless Chromium driven by Selenium.

Needs Debian's ``chromium`` and ``chromium-driver`` (``.ci/run`` installs
them; the README says how).  The test fails, never skips, without them.
With ``MARSMARKET_REPLAY_SCREENSHOT=PATH`` it also keeps its screenshot
there (the README's picture is made this way).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from marsmarket.formats.trace import TraceFile
from marsmarket.replay import write_replay

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
#: The launch flags that work headless as root on a closed network (no background connections).
FLAGS = [
    "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage",
    "--window-size=1400,900",
]  # fmt: skip


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """A headless Chromium (quit at the end)."""
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not os.path.exists(p)]
    if missing:
        pytest.fail(f"{', '.join(missing)} missing: apt-get install chromium chromium-driver (see the README)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in [*FLAGS, f"--user-data-dir={tmp_path_factory.mktemp('chromium')}"]:
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        yield driver
    finally:
        driver.quit()


def _errors(driver: Any) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def _final_poses(tf: TraceFile) -> dict[str, tuple[float, float]]:
    out = {r["id"]: (float(r["x"]), float(r["y"])) for r in tf.header["scenario"]["rovers"]}
    for e in tf.of("pose"):
        out.update({r: (p[0], p[1]) for r, p in e["rovers"].items()})
    return out


def _nonblank(png: Path) -> tuple[int, float]:
    from PIL import Image, ImageStat

    with Image.open(png) as img:
        rgb = img.convert("RGB")
        colours = len(rgb.getcolors(maxcolors=1 << 20) or [])
        spread = max(ImageStat.Stat(rgb).stddev)
    return colours, spread


def test_replay_plays_in_chromium(browser: Any, mission_trace: tuple[Path, TraceFile], tmp_path: Path) -> None:
    """No JavaScript error; clicking an event moves the time; at the slider's end every rock is done and every
    rover stands at its last traced position; the screenshot is not blank."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    _, tf = mission_trace
    page = tmp_path / "mission.html"
    write_replay(tf, page)
    browser.get(page.as_uri())
    assert _errors(browser) == [] and not browser.find_element(By.ID, "error").is_displayed()
    slider = browser.find_element(By.ID, "slider")
    assert float(slider.get_attribute("value")) == 0.0

    death = browser.find_element(By.CSS_SELECTOR, "#events li.death")
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'})", death)
    death.click()
    t_death = float(death.get_attribute("data-t"))
    assert t_death == tf.of("death")[0]["t"] and float(slider.get_attribute("value")) == t_death
    assert browser.find_element(By.ID, "clock").text.startswith(f"{t_death:.1f} s")
    assert "current" in (death.get_attribute("class") or "")
    states = {e.get_attribute("data-state") for e in browser.find_elements(By.CSS_SELECTOR, "[data-rock]")}
    assert {"done", "held"} <= states  # mid-mission: some done, some still to do
    shot = tmp_path / "replay.png"
    browser.save_screenshot(str(shot))
    colours, spread = _nonblank(shot)
    assert colours > 50 and spread > 10
    if os.environ.get("MARSMARKET_REPLAY_SCREENSHOT"):
        shutil.copyfile(shot, os.environ["MARSMARKET_REPLAY_SCREENSHOT"])

    slider.send_keys(Keys.END)
    assert float(slider.get_attribute("value")) == pytest.approx(max(e["t"] for e in tf.events))
    rocks = browser.find_elements(By.CSS_SELECTOR, "[data-rock]")
    assert len(rocks) == len(tf.header["scenario"]["tasks"])
    assert {r.get_attribute("data-rock"): r.get_attribute("data-state") for r in rocks} == {
        t["id"]: "done" for t in tf.header["scenario"]["tasks"]
    }
    height = tf.header["scenario"]["field"]["height"]
    for rover, (x, y) in _final_poses(tf).items():
        g = browser.find_element(By.CSS_SELECTOR, f'[data-rover="{rover}"]')
        assert (float(g.get_attribute("data-x")), float(g.get_attribute("data-y"))) == pytest.approx((x, y), abs=1e-3)
        assert g.get_attribute("transform") == f"translate({x:g},{round(height - y, 3):g})"
    (death,) = tf.of("death")
    dead = browser.find_element(By.CSS_SELECTOR, f'[data-rover="{death["rover"]}"]')
    assert "dead" in (dead.get_attribute("class") or "")
    assert _errors(browser) == []
