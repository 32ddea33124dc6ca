"""The operator board in a real headless Chromium (Debian's /usr/bin/chromium, driven by
Playwright for Python; nothing downloads a browser).

Run by tests/board/mod.rs against `geartwin twin --http … --board-config …` while a rig publishes
an asset whose pinion defect starts early. Checks, as an operator:
  - the fleet page lists the asset and, after the onset, its pinion alarm;
  - the charts are drawn: canvas/svg elements exist, and a screenshot of each chart region has
    more than a background's colours;
  - the asset page draws the trends, the spectrum and both Poincaré sections;
  - the first button named "Acknowledge" is clicked and the row turns acknowledged;
and as a viewer: no Acknowledge button is offered and a command posted anyway is refused (403).
Any console error or page error fails the run. Prints one JSON line with what it saw and
writes screenshots into --out.
"""

import argparse
import json
import struct
import sys
import time
import zlib

from playwright.sync_api import sync_playwright

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def png_colours(data):
    """Distinct colours of an 8-bit RGB/RGBA non-interlaced PNG (what Chromium writes)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width, height, channels = 8, b"", 0, 0, 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and interlace == 0, (depth, interlace)
            channels = {2: 3, 6: 4}[colour]
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * channels
    prev = bytearray(stride)
    colours = set()
    i = 0
    for _ in range(height):
        f = raw[i]
        line = bytearray(raw[i + 1 : i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - channels] if x >= channels else 0
            b = prev[x]
            c = prev[x - channels] if x >= channels else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        for x in range(0, stride, channels):
            colours.add(bytes(line[x : x + 3]))
        prev = line
    return len(colours)


def watch_console(page, errors):
    page.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(f"page error: {e}"))


def drawn(page, selector, out, name):
    """Screenshot of the element: its number of colours (a blank chart has one or two). A live
    page redraws some figures on every update (the fleet's sparklines are new elements each
    time), so an element replaced between finding it and taking its picture is found again."""
    for attempt in range(5):
        try:
            shot = page.locator(selector).first.screenshot(path=f"{out}/{name}.png")
            return png_colours(shot)
        except Exception as e:  # noqa: BLE001 - only the detached element is retried
            if "not attached" not in str(e) or attempt == 4:
                raise
            page.wait_for_timeout(100)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--asset", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--operator", required=True, help="user:password")
    ap.add_argument("--viewer", required=True, help="user:password")
    ap.add_argument("--timeout-s", type=float, default=150)
    a = ap.parse_args()
    seen = {}
    errors = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        user, password = a.operator.split(":", 1)
        ctx = browser.new_context(
            http_credentials={"username": user, "password": password},
            viewport={"width": 1400, "height": 1000},
        )
        page = ctx.new_page()
        watch_console(page, errors)
        page.goto(a.url)
        page.get_by_role("link", name=a.asset, exact=True).first.wait_for(timeout=60_000)
        seen["asset_listed"] = True
        # The pinion alarm appears in the alarm list once the defect has persisted.
        row = page.locator("#alarm-rows tr", has_text=a.asset).filter(has_text="pinion")
        row.first.wait_for(timeout=a.timeout_s * 1000)
        seen["alarm_row"] = row.first.inner_text()
        body = page.locator("body").inner_text()
        seen["page_mentions_pinion_alarm"] = a.asset in body and "pinion" in body
        seen["fleet_canvas_svg"] = page.locator("canvas, svg").count()
        page.wait_for_timeout(1500)
        seen["fleet_trend_colours"] = drawn(page, "#fleet-trend canvas", a.out, "fleet-trend")
        seen["sparkline_colours"] = drawn(page, ".tile svg", a.out, "sparkline")
        page.screenshot(path=f"{a.out}/board-fleet.png", full_page=True)

        # The asset page: trends, spectrum with the twin, residual, both sections.
        asset_page = ctx.new_page()
        watch_console(asset_page, errors)
        asset_page.goto(f"{a.url}asset/{a.asset}")
        asset_page.locator("#spectrum-chart canvas").first.wait_for(timeout=60_000)
        asset_page.wait_for_timeout(1500)
        seen["asset_canvas_svg"] = asset_page.locator("canvas, svg").count()
        for name in ["severity-chart", "hi-chart", "spectrum-chart", "residual-chart"]:
            seen[f"{name}_colours"] = drawn(asset_page, f"#{name} canvas", a.out, name)
        for name in ["poincare-mesh", "poincare-forcing"]:
            seen[f"{name}_colours"] = drawn(asset_page, f"#{name}", a.out, name)
        seen["asset_page_text"] = asset_page.locator("#evidence").inner_text()[:300]
        # The pinion's remaining life: shown once the alert has held for a few windows.
        asset_page.locator("#prognosis-text").filter(has_text="pinion").first.wait_for(timeout=60_000)
        seen["prognosis_text"] = asset_page.locator("#prognosis-text").inner_text()
        seen["prognosis-chart_colours"] = drawn(asset_page, "#prognosis-chart canvas", a.out, "prognosis-chart")
        asset_page.screenshot(path=f"{a.out}/board-asset.png", full_page=True)
        link = asset_page.locator("#download-link").get_attribute("href")
        download = asset_page.request.get(a.url.rstrip("/") + link)
        seen["download_status"] = download.status
        seen["download_magic"] = download.body()[:8].hex()

        # Acknowledge: the first button of that name, then the row shows the new state.
        button = page.get_by_role("button", name="Acknowledge", exact=True).first
        button.click()
        deadline = time.time() + 30
        while time.time() < deadline:
            text = page.locator("#alarm-rows").inner_text()
            if "pinion" in text and "acknowledged" in text.replace("unacknowledged", ""):
                break
            page.wait_for_timeout(250)
        seen["after_ack"] = page.locator("#alarm-rows").inner_text()
        seen["operator_shelve_buttons"] = page.get_by_role("button", name="Shelve", exact=True).count()
        seen["command_result"] = page.locator("#command-result").inner_text()

        # A viewer sees the alarm but is offered no button, and the API refuses it.
        vuser, vpassword = a.viewer.split(":", 1)
        vctx = browser.new_context(http_credentials={"username": vuser, "password": vpassword})
        vpage = vctx.new_page()
        watch_console(vpage, errors)
        vpage.goto(a.url)
        vpage.locator("#alarm-rows tr", has_text=a.asset).first.wait_for(timeout=30_000)
        seen["viewer_buttons"] = vpage.get_by_role("button").count()
        refused = vpage.request.post(
            a.url + "api/command",
            data=json.dumps({"asset": a.asset, "location": "pinion", "level": "alert", "action": "acknowledge"}),
            headers={"content-type": "application/json"},
        )
        seen["viewer_post_status"] = refused.status
        anonymous = p.request.new_context().get(a.url + "api/fleet")
        seen["anonymous_status"] = anonymous.status
        browser.close()
    seen["errors"] = errors
    print(json.dumps(seen))
    return 0


if __name__ == "__main__":
    sys.exit(main())
