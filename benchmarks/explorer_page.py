"""The explorer page's size and open time in headless Chromium (issue 25: < 10 MB, < 3 s).

    python benchmarks/explorer_page.py STUDY/report/explorer.html [--repeat 5] [--shots PREFIX]

Opens the page ``--repeat`` times in a fresh headless Chromium (Debian's ``chromium`` and
``chromium-driver``, driven by selenium, as the tests do) and prints its size and the open time:
from the navigation's start until the page says it is ready (plots, the picked design's panel and
the rule drawn), as the page measures it (``performance.now()``) and as the driver sees it (from
``get`` to ready). ``--shots PREFIX`` also writes PREFIX_first.png (what a user sees first) and
PREFIX_picked.png (after clicking a design on the front) at 1400 x 900. Every request the page
makes is counted; any but the file itself is an error.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--window-size=1400,900",
]


def driver():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for a in FLAGS + [f"--user-data-dir={tempfile.mkdtemp(prefix='explorer-bench-')}"]:
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    return webdriver.Chrome(service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"), options=opts)


def open_once(d, uri: str) -> tuple[float, float]:
    t0 = time.perf_counter()
    d.get(uri)
    while not d.execute_script("return window.explorerReady === true"):
        if time.perf_counter() - t0 > 60:
            raise SystemExit("the page did not get ready in 60 s")
        time.sleep(0.01)
    wall = time.perf_counter() - t0
    in_page = d.execute_script("return window.explorerTimings.done") / 1e3
    return in_page, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("page", type=Path)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--shots", metavar="PREFIX", default=None)
    a = ap.parse_args(argv)
    uri = a.page.resolve().as_uri()
    size = a.page.stat().st_size
    times = []
    for _ in range(a.repeat):  # a fresh browser each time: no cache
        d = driver()
        try:
            times.append(open_once(d, uri))
            if a.shots and not len(times) > 1:
                d.save_screenshot(f"{a.shots}_first.png")
                d.execute_script("""const gd = document.getElementById("pairs"), fl = gd._fullLayout;
                  const t = gd.data.find(t => t.xaxis === "x" && t.customdata && t.visible === true);
                  // a precomputed design (renderings, MJCF) other than the rule's pick, the last of the trace
                  const ks = t.customdata.map((id, k) => k).filter(k => window.explorer.data.precomputed[String(t.customdata[k])]
                    && t.customdata[k] !== window.explorer.state.rulePick);
                  const k = ks.length ? ks[ks.length - 1] : t.customdata.length - 1;
                  window.__target = [t.customdata[k], gd.getBoundingClientRect().left + fl.xaxis._offset + fl.xaxis.l2p(t.x[k]),
                                     gd.getBoundingClientRect().top + fl.yaxis._offset + fl.yaxis.l2p(t.y[k])];""")
                from selenium.webdriver.common.actions.action_builder import ActionBuilder

                _, x, y = d.execute_script("return window.__target")
                act = ActionBuilder(d)
                act.pointer_action.move_to_location(int(x), int(y)).pause(0.3).click()
                act.perform()
                time.sleep(0.5)
                d.save_screenshot(f"{a.shots}_picked.png")
            reqs = [json.loads(e["message"])["message"] for e in d.get_log("performance")]
            urls = [
                m["params"]["request"]["url"]
                for m in reqs
                if m["method"] == "Network.requestWillBeSent" and m["params"].get("documentURL") == uri
            ]
            other = [u for u in urls if u != uri and not u.startswith(("data:", "blob:"))]
            if other:
                print(f"error: the page requested {other}", file=sys.stderr)
                return 1
        finally:
            d.quit()
    inp = [t[0] for t in times]
    wall = [t[1] for t in times]
    print(
        f"{a.page}: {size / 1e6:.2f} MB; open time over {len(times)} fresh browsers: median {statistics.median(inp):.2f} s "
        f"(in the page, from navigation start; min {min(inp):.2f}, max {max(inp):.2f}), median {statistics.median(wall):.2f} s "
        f"as the driver sees it; no request but the file"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
