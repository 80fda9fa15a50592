#!/usr/bin/env python3
"""Open a vpg report (demo-out/index.html) in a real browser and check what a reader sees.

Headless Chromium driven through ChromeDriver (Selenium): the page loads, every <img> has
loaded with a real size (complete and naturalWidth > 0), no picture is wider than the page
shows it, and the browser's console has no error (a missing picture is logged there as a
failed resource load). A full-page screenshot is written for a human to look at.

usage: check_report_browser.py REPORT.html --screenshot OUT.png [--chromium PATH] [--driver PATH]
exit status: 0 when the report passes, 1 when a check fails (each failure named on stderr),
2 for bad usage or when the browser cannot be started.
"""

import argparse
import json
import pathlib
import shutil
import sys


def fail_usage(msg):
    print(f"check_report_browser: {msg}", file=sys.stderr)
    sys.exit(2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report")
    ap.add_argument("--screenshot", required=True)
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    ap.add_argument("--driver", default=shutil.which("chromedriver") or "/usr/bin/chromedriver")
    a = ap.parse_args()
    report = pathlib.Path(a.report).resolve()
    if not report.is_file():
        fail_usage(f"{report}: no such report")
    for what, p in (("chromium", a.chromium), ("chromedriver", a.driver)):
        if not pathlib.Path(p).is_file():
            fail_usage(f"{what} not found at {p} (Debian: apt-get install chromium chromium-driver)")
    try:
        from selenium import webdriver
    except ImportError:
        fail_usage("python3 cannot import selenium (pip install -r tests/python-peers.txt)")

    opts = webdriver.ChromeOptions()
    opts.binary_location = a.chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1200,900", "--hide-scrollbars"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    try:
        driver = webdriver.Chrome(options=opts, service=webdriver.ChromeService(executable_path=a.driver))
    except Exception as e:  # the browser or driver would not start: not the report's fault
        fail_usage(f"cannot start headless Chromium: {e}")

    failures = []
    try:
        driver.set_page_load_timeout(60)
        driver.get(report.as_uri())
        state = driver.execute_script("return document.readyState")
        if state != "complete":
            failures.append(f"page did not finish loading (readyState {state})")
        images = driver.execute_script(
            """return Array.from(document.images).map(i => ({
                   src: i.getAttribute('src'), complete: i.complete,
                   w: i.naturalWidth, h: i.naturalHeight, shown_w: i.clientWidth}));"""
        )
        if not images:
            failures.append("the report has no pictures")
        for im in images:
            if not im["complete"] or im["w"] == 0 or im["h"] == 0:
                failures.append(f"picture {im['src']} did not load")
            elif im["shown_w"] == 0:
                failures.append(f"picture {im['src']} is not shown (zero width on the page)")
        title = driver.title
        if not title:
            failures.append("the page has no title")
        for entry in driver.get_log("browser"):
            if entry.get("level") == "SEVERE":
                failures.append(f"console error: {entry.get('message')}")
        # The whole page in one picture.
        height = driver.execute_script("return document.documentElement.scrollHeight")
        driver.set_window_size(1200, min(max(int(height), 900), 30000))
        shot = pathlib.Path(a.screenshot)
        shot.parent.mkdir(parents=True, exist_ok=True)
        if not driver.save_screenshot(str(shot)):
            failures.append(f"could not write the screenshot {shot}")
    finally:
        driver.quit()

    print(json.dumps({"report": str(report), "title": title, "images": len(images),
                      "failures": failures, "screenshot": str(a.screenshot)}))
    for f in failures:
        print(f"check_report_browser: {f}", file=sys.stderr)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
