"""The board's page of a drivetrain asset in a real headless Chromium (Debian's
/usr/bin/chromium, driven by Playwright for Python; nothing downloads a browser).

Run by tests/python_client.rs against `geartwin twin --assets … --http …` after a DAQ has
streamed real PHM 2009 runs. Checks, as an operator would look:
  - the fleet page lists the asset;
  - the asset page shows the drivetrain section (and hides the twin's sections): one row per
    gear and bearing of the gearbox file, each with its HI and its alarms;
  - the envelope spectrum is drawn (a screenshot of the chart has more than a background's
    colours) with the bearing legend.
Any console error or page error fails the run. Prints one JSON object with what it saw and
writes screenshots into --out.
"""

import argparse
import json
import sys

from playwright.sync_api import sync_playwright

from board_browser import CHROMIUM_ARGS, drawn, watch_console


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--asset", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    seen = {}
    errors = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
        page = ctx.new_page()
        watch_console(page, errors)
        page.goto(a.url)
        page.get_by_role("link", name=a.asset, exact=True).first.wait_for(timeout=60_000)
        seen["asset_listed"] = True

        page.goto(f"{a.url}asset/{a.asset}")
        page.locator("#drivetrain").wait_for(state="visible", timeout=60_000)
        page.locator("#component-rows tr").first.wait_for(timeout=60_000)
        page.locator("#envelope-chart canvas").first.wait_for(timeout=60_000)
        page.wait_for_timeout(1500)
        rows = []
        for tr in page.locator("#component-rows tr").all():
            cells = [td.inner_text() for td in tr.locator("td").all()]
            rows.append(
                {
                    "component": tr.get_attribute("data-component"),
                    "masked": "masked" in (tr.get_attribute("class") or ""),
                    "cells": cells,
                }
            )
        seen["components"] = rows
        seen["reason"] = page.locator("#drivetrain-reason").inner_text()
        seen["legend"] = page.locator("#envelope-legend").inner_text()
        seen["twin_sections_visible"] = sum(
            1 for s in page.locator(".twin-only").all() if s.is_visible()
        )
        seen["envelope_colours"] = drawn(page, "#envelope-chart canvas", a.out, "envelope")
        page.screenshot(path=f"{a.out}/board-drivetrain.png", full_page=True)
        browser.close()
    seen["errors"] = errors
    print(json.dumps(seen))
    return 0


if __name__ == "__main__":
    sys.exit(main())
