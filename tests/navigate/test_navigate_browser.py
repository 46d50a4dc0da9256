#!/usr/bin/python3
"""endoproto-navigate's page in a real browser: Debian's headless Chromium driven through
WebDriver (chromium-driver, python3-selenium), on the s-tube sample made by the project's stages.

Checks, in one session recorded with --record:
  - the page loads with every outside address unresolvable, and requests nothing outside
    127.0.0.1 (Chromium's own chrome:// pages aside);
  - frames arrive at >= 30 per second at 640 x 480 (counted by the page over 3 s; a shortfall
    while the load average exceeds the cores is reported, not judged);
  - holding Up pushes the chain: the depth grows by the speed times the time held (5 mm/s for
    1.5 s: 7.5 mm; accepted 4 to 11 mm for the speed ramps and the key timing of WebDriver), and
    the head camera's image changes;
  - keys 2 and 3 switch the controller to follow and agents;
  - a gamepad's left stick (a stand-in for navigator.getGamepads) pushes the chain;
  - a second browser watches: it gets frames and states, its Up key is refused and moves nothing;
    when the first browser leaves, it controls;
  - SIGINT ends the program with exit 0, and endoproto-simulate --replay of the recorded log
    gives the recorded trajectory byte for byte.
With --screenshot PATH it saves the first browser's page (docs/navigate.png).
Exits 77 (skipped) when Chromium or its driver is not installed.

  test_navigate_browser.py --bin DIR --work DIR [--screenshot PATH]
"""
import argparse
import filecmp
import os
import shutil
import subprocess
import sys
import time
from urllib.parse import urlparse

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import navigate_harness as h  # noqa: E402

check = h.Checks()


def outside_requests(urls, port):
    bad = []
    for u in urls:
        p = urlparse(u)
        if p.scheme in ("chrome", "data", "blob", "about", "devtools", "chrome-extension"):
            continue
        if p.hostname != "127.0.0.1" or p.port != port:
            bad.append(u)
    return bad


def save_screenshot(browser, path):
    """The page as PNG, reduced to a palette of 256 colours when Pillow is there (a small file)."""
    browser.driver.save_screenshot(path)
    try:
        from PIL import Image
        Image.open(path).convert("RGB").quantize(256).save(path, optimize=True)
    except ImportError:
        pass
    print(f"screenshot: {path} ({os.path.getsize(path) // 1024} KiB)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--screenshot")
    args = ap.parse_args()
    if not h.chromium_available():
        print("SKIP: chromium or chromedriver is not installed (scripts/install-deps installs them)")
        sys.exit(h.SKIP)
    os.makedirs(args.work, exist_ok=True)
    inputs = h.make_inputs(args.bin, args.work)
    record = os.path.join(args.work, "session")
    shutil.rmtree(record, ignore_errors=True)
    h.CHROMIUM_FLAGS.append("--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1")
    nav = h.Navigator(args.bin, inputs, ["--record", record])
    a = b = None
    try:
        a = h.Browser()
        a.open(nav.url)
        a.wait("the first browser controls and shows frames",
               lambda: (s := a.stats()) and s["role"] == "control" and s["frames"] > 5 and s["state"])
        check(a.driver.execute_script("return !!document.querySelector('#view3d canvas')"),
              "three.js loaded: the 3D view has its canvas")
        bad = outside_requests(a.network_urls(), nav.port)
        check(not bad, f"nothing requested outside 127.0.0.1 ({len(a.requests)} requests; outside: {bad[:5]})")

        time.sleep(1.0)
        n0, t0 = a.stats()["frames"], time.time()
        time.sleep(3.0)
        s = a.stats()
        rate = (s["frames"] - n0) / (time.time() - t0)
        size = (s["lastFrame"]["width"], s["lastFrame"]["height"])
        check(size == (640, 480), f"frames are {size[0]} x {size[1]}")
        # A frame rate is a figure of the machine as much as of the program: with more runnable
        # processes than cores (other builds), a shortfall is reported and not judged.
        load = os.getloadavg()[0]
        if rate < 30 and load > os.cpu_count():
            print(f"WARN frames arrive at {rate:.1f}/s, below 30, under a load average of {load:.1f} "
                  f"on {os.cpu_count()} cores: not judged")
        else:
            check(rate >= 30, f"frames arrive at {rate:.1f}/s (>= 30; load average {load:.1f})")

        from selenium.webdriver.common.keys import Keys
        digest0 = a.camera_digest()
        d0 = s["state"]["insertion_mm"]
        a.key(Keys.ARROW_UP, hold_s=1.5)
        time.sleep(0.5)
        d1 = a.stats()["state"]["insertion_mm"]
        check(4.0 <= d1 - d0 <= 11.0, f"Up held 1.5 s at 5 mm/s pushes the chain {d1 - d0:.2f} mm (7.5 expected)")
        digest1 = a.camera_digest()
        check(digest1 != digest0, f"the head camera's image changed (mean red {digest0[1]:.1f} -> {digest1[1]:.1f})")

        a.key("2")
        a.wait("key 2 switches to follow", lambda: a.stats()["state"]["controller"] == "follow", 5)
        a.key("3")
        a.wait("key 3 switches to agents", lambda: a.stats()["state"]["controller"] == "agents", 5)
        check(True, "keys 2 and 3 switch the controller to follow and agents")
        if args.screenshot:  # deeper, into the bends, where the chain presses on the wall
            a.driver.execute_script("window.navSend({type: 'push', speed_mm_s: 10});")
            time.sleep(2.5)
            a.driver.execute_script("window.navSend({type: 'push', speed_mm_s: 0});")
            time.sleep(1.0)
            save_screenshot(a, args.screenshot)

        # A gamepad (the Gamepad API, here a stand-in the page polls like a real one): the left
        # stick pushed fully up pushes at the speed bound (20 mm/s: 0.5 s of it is 10 mm, at least
        # 5 allowing for the ramp), released it stops the chain.
        a.driver.execute_script('''
            window.fakePad = {id: 'test pad', axes: [0, -1, 0, 0], buttons: Array.from({length: 16}, () => ({pressed: false}))};
            navigator.getGamepads = () => [window.fakePad];''')
        d4 = a.stats()["state"]["insertion_mm"]
        time.sleep(0.5)
        a.driver.execute_script("window.fakePad.axes = [0, 0, 0, 0];")
        a.wait("the chain stops when the stick is released", lambda: a.stats()["state"]["speed_mm_s"] == 0.0, 10)
        time.sleep(0.3)
        d5 = a.stats()["state"]["insertion_mm"]
        time.sleep(0.5)
        d6 = a.stats()["state"]["insertion_mm"]
        full = a.stats()["info"]["max_insertion_mm"]
        check((d5 - d4 >= 5.0 or d5 >= full - 0.5) and abs(d6 - d5) < 0.05,
              f"the gamepad's stick pushes the chain {d5 - d4:.2f} mm, released it stops ({d5:.2f} -> {d6:.2f} mm)")
        a.driver.execute_script("navigator.getGamepads = () => [];")

        b = h.Browser()
        b.open(nav.url)
        b.wait("the second browser watches and shows frames",
               lambda: (s := b.stats()) and s["role"] == "watch" and s["frames"] > 5 and s["state"])
        d2 = a.stats()["state"]["insertion_mm"]
        b.key(Keys.ARROW_UP, hold_s=0.5)
        b.wait("the watcher's command is refused", lambda: b.stats()["refused"] > 0, 5)
        time.sleep(0.3)
        d3 = a.stats()["state"]["insertion_mm"]
        check(abs(d3 - d2) < 0.05, f"the watcher's Up moved nothing ({d2:.3f} -> {d3:.3f} mm)")
        a.quit()
        a = None
        b.wait("the watcher takes over when the controller leaves", lambda: b.stats()["role"] == "control", 10)
        check(True, "the second browser controls once the first has left")
    finally:
        for x in (a, b):
            if x:
                x.quit()
        rc = nav.stop()
    check(rc == 0, f"SIGINT ends the program with exit 0 (got {rc})")

    log = os.path.join(record, "commands.jsonl")
    recorded = os.path.join(record, "trajectory.csv")
    replayed = os.path.join(args.work, "replayed.csv")
    r = subprocess.run([os.path.join(args.bin, "endoproto-simulate"), "--replay", log, "--out", replayed, "--quiet"],
                       capture_output=True, text=True)
    check(r.returncode == 0, f"endoproto-simulate --replay ran ({r.returncode}: {r.stderr.strip()[-300:]})")
    if r.returncode == 0:
        check(filecmp.cmp(recorded, replayed, shallow=False),
              f"the replayed trajectory equals the recorded one byte for byte ({os.path.getsize(recorded)} bytes)")
    check.finish("endoproto-navigate works in Chromium")


if __name__ == "__main__":
    main()
