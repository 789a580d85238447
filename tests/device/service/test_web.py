"""The service's page in a real browser (Debian's chromium, headless, driven by Selenium) against
a real `vkvol serve` with a token: the page asks for the token, shows a job submitted meanwhile
appear and complete without a reload, with its thumbnail decoded; the job's page lists its
tasks with theirs; and the page's Cancel button cancels a slow job."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.remote.webdriver import WebDriver
from selenium.webdriver.remote.webelement import WebElement
from selenium.webdriver.support import expected_conditions
from selenium.webdriver.support.wait import WebDriverWait
from support.paths import DATA, SCENES
from support.service import TOKEN, Deployment, wait_for

from .conftest import Deploy

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


@pytest.fixture
def browser(deploy: Deploy) -> Iterator[WebDriver]:
    """Headless chromium, quit before the deployment stops (an open event stream would keep
    `vkvol serve` waiting for it)."""
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--window-size=1280,1000"):  # fmt: skip
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(CHROMEDRIVER))
    try:
        yield driver
    finally:
        driver.quit()


def until(driver: WebDriver, condition: Callable[[WebDriver], Any], seconds: float = 30) -> Any:
    return WebDriverWait(driver, seconds, poll_frequency=0.05).until(condition)


def image_width(driver: WebDriver, image: WebElement) -> int:
    return int(driver.execute_script("return arguments[0].naturalWidth", image))


def test_the_page_follows_jobs_live_and_cancels_one(deploy: Deploy, browser: WebDriver) -> None:
    started = time.monotonic()
    service: Deployment = deploy("embedded")
    browser.get(f"{service.api.url}/")
    # Asked for the token, since the API answered 401.
    token = until(browser, expected_conditions.visibility_of_element_located((By.ID, "token")))
    assert browser.execute_script("return sessionStorage.getItem('vkvol-token')") is None
    token.send_keys(TOKEN)
    browser.find_element(By.ID, "login-submit").click()
    until(browser, lambda d: "live" in d.find_element(By.ID, "connection").get_attribute("class"))
    assert browser.find_element(By.ID, "empty").is_displayed()
    browser.execute_script("window.vkvolLoaded = true")  # gone if the page were loaded again

    sweep = {"scene_file": str(SCENES / "homogeneous-box.toml"),
             "set": ["image.width=64", "image.height=48"],
             "sweep": {"volume.density": [1.0, 2.0]}}  # fmt: skip
    with service.client() as client:
        job = client.post("/v1/jobs", json=sweep).json()
    row = f'#jobs tr[data-job-id="{job["id"]}"]'
    shown = until(browser, lambda d: d.find_elements(By.CSS_SELECTOR, row))[0]
    states = []
    deadline = time.monotonic() + 60
    while not states or states[-1] != "completed":
        assert time.monotonic() < deadline, states
        state = shown.find_element(By.CSS_SELECTOR, ".state").text
        if not states or states[-1] != state:
            states.append(state)
        time.sleep(0.05)
    assert states[0] in ("queued", "active") and states[-1] == "completed", states
    assert shown.find_element(By.CSS_SELECTOR, ".name").text == "homogeneous-box"
    assert shown.find_element(By.CSS_SELECTOR, ".count").text == "2/2"
    thumbnail = until(browser, lambda d: d.find_element(By.CSS_SELECTOR, f"{row} img.thumb"))
    until(browser, lambda d: image_width(d, thumbnail) > 0)
    assert (image_width(browser, thumbnail), thumbnail.get_attribute("src")[:5]) == (64, "blob:")

    # The job's page: its tasks, each with its state, overrides and decoded image.
    shown.click()
    until(browser, lambda d: d.current_url.endswith(f"/jobs/{job['id']}"))
    tasks = until(browser, lambda d: d.find_elements(By.CSS_SELECTOR, "#tasks tbody tr"))
    assert [t.find_element(By.CSS_SELECTOR, ".name").text for t in tasks] == [
        "homogeneous-box-0000", "homogeneous-box-0001"]  # fmt: skip
    assert [t.find_element(By.CSS_SELECTOR, ".state").text for t in tasks] == ["completed"] * 2
    assert "volume.density=2.0" in tasks[1].find_element(By.CSS_SELECTOR, ".overrides").text
    assert [t.find_element(By.CSS_SELECTOR, ".attempt").text for t in tasks] == ["1", "1"]
    for task in tasks:
        image = task.find_element(By.CSS_SELECTOR, "img.thumb")
        until(browser, lambda d, image=image: image_width(d, image) == 64)
        assert [a.text for a in task.find_elements(By.CSS_SELECTOR, ".files a")] == ["EXR", "PNG"]
    assert browser.find_element(By.ID, "job-state").text == "completed"
    assert not browser.find_element(By.ID, "cancel").is_enabled()

    # A slow job (minutes of shader per sample), canceled from its page.
    case = DATA / "validate" / "expect_fail" / "slow_loop.expect_fail"
    request = {"scene_toml": (case / "scene.toml").read_text(), "name": "slow-loop",
               "files": {"loop.glsl": (case / "loop.glsl").read_text()}}  # fmt: skip
    with service.client() as client:
        slow = client.post("/v1/jobs", json=request).json()
    browser.find_element(By.CSS_SELECTOR, "a[data-route][href='/']").click()
    slow_row = f'#jobs tr[data-job-id="{slow["id"]}"]'
    until(browser, lambda d: d.find_elements(By.CSS_SELECTOR, slow_row))[0].click()
    until(browser, lambda d: d.find_element(By.ID, "job-state").text == "active")
    cancel = browser.find_element(By.ID, "cancel")
    assert cancel.is_enabled() and not browser.find_element(By.ID, "retry").is_enabled()
    cancel.click()
    until(browser, expected_conditions.alert_is_present(), 5).accept()
    until(browser, lambda d: d.find_element(By.ID, "job-state").text == "canceled")
    assert browser.find_element(By.ID, "retry").is_enabled()
    with service.client() as client:
        assert wait_for(client, slow["id"], seconds=5)["state"] == "canceled"

    assert browser.execute_script("return window.vkvolLoaded") is True  # never reloaded
    assert browser.execute_script("return sessionStorage.getItem('vkvol-token')") == TOKEN
    # The only errors in the console are the 401 that made the page ask for the token.
    errors = [entry["message"] for entry in browser.get_log("browser")
              if entry["level"] == "SEVERE" and "401" not in entry["message"]]  # fmt: skip
    assert errors == []
    assert time.monotonic() - started < 60
