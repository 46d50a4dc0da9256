"""Shared by the navigation tests and scripts/bench-navigate: the s-tube sample's inputs made with
the project's own stages (pipeline/Makefile), endoproto-navigate started on a free port, headless
Chromium driven through WebDriver (Debian's chromium, chromium-driver, python3-selenium) and a
WebSocket client (python3-websocket).
"""
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time

TOP = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DESIGN = os.path.join(TOP, "samples", "designs", "short-10-links.json")
SKIP = 77

# The flags the brief of the closed network needs: without the background-networking ones
# Chromium tries to reach its services and the sandbox refuses the connections.
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--disable-dev-shm-usage", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                  "--window-size=1400,1100"]


class Checks:
    """Named checks, each printed ok or FAIL; finish() exits non-zero when any failed."""

    def __init__(self):
        self.failures = []

    def __call__(self, ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            self.failures.append(what)

    def finish(self, success):
        if self.failures:
            sys.exit(f"{len(self.failures)} check(s) failed")
        print(success)


def make_inputs(bin_dir, work):
    """The s-tube case's grid, centreline and mesh in work/s-tube (make skips what is up to date)."""
    out = os.path.join(work, "s-tube")
    r = subprocess.run(["make", "-C", os.path.join(TOP, "pipeline"), "CASE=s-tube", f"BIN={bin_dir}", f"OUT={out}",
                        os.path.join(out, "centreline-report.json")], capture_output=True, text=True)
    if r.returncode != 0:
        sys.stderr.write(r.stdout[-3000:] + r.stderr[-3000:])
        sys.exit("FAIL: making the s-tube inputs")
    return {"grid": os.path.join(out, "grid.nrrd"), "centreline": os.path.join(out, "centreline.vtp"),
            "mesh": os.path.join(out, "mesh.vtp"), "design": DESIGN}


class Navigator:
    """endoproto-navigate on a free port of 127.0.0.1; stop() sends SIGINT and waits."""

    def __init__(self, bin_dir, inputs, extra=()):
        cmd = [os.path.join(bin_dir, "endoproto-navigate"), "--grid", inputs["grid"], "--centreline",
               inputs["centreline"], "--mesh", inputs["mesh"], "--design", inputs["design"], "--port", "0",
               *extra]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        m = re.search(r"open (http://127\.0\.0\.1:(\d+)/)", line)
        if not m:
            self.proc.kill()
            sys.exit(f"FAIL: endoproto-navigate printed {line!r}, stderr: {self.proc.stderr.read()[-2000:]}")
        self.url, self.port = m.group(1), int(m.group(2))
        self.ws_url = f"ws://127.0.0.1:{self.port}/ws"

    def alive(self):
        return self.proc.poll() is None

    def stop(self, timeout=20):
        if self.alive():
            self.proc.send_signal(signal.SIGINT)
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
            sys.exit("FAIL: endoproto-navigate did not stop within %d s of SIGINT" % timeout)
        self.stderr = err
        return self.proc.returncode


def chromium_available():
    return shutil.which("chromium") and shutil.which("chromedriver")


class Browser:
    """One headless Chromium with a fresh profile, its network log kept (every request it makes)."""

    def __init__(self):
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
        self.profile = tempfile.mkdtemp(prefix="endoproto-navigate-chromium-")
        options = webdriver.ChromeOptions()
        options.binary_location = shutil.which("chromium")
        for f in CHROMIUM_FLAGS:
            options.add_argument(f)
        options.add_argument(f"--user-data-dir={self.profile}")
        options.set_capability("goog:loggingPrefs", {"performance": "ALL"})
        self.driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
        self.driver.set_page_load_timeout(60)
        self.requests = []

    def open(self, url):
        self.driver.get(url)

    def wait(self, what, predicate, timeout=30.0):
        """Polls predicate() until it is true; exits with FAIL naming `what` on timeout."""
        t0 = time.time()
        while time.time() - t0 < timeout:
            v = predicate()
            if v:
                return v
            time.sleep(0.05)
        sys.exit(f"FAIL: {what} (waited {timeout:.0f} s)")

    def stats(self):
        return self.driver.execute_script("return window.navStats ? JSON.parse(JSON.stringify(window.navStats)) : null;")

    def key(self, key, hold_s=0.0):
        """A key press through WebDriver's input (real keydown and keyup events)."""
        from selenium.webdriver.common.action_chains import ActionChains
        chain = ActionChains(self.driver).key_down(key)
        if hold_s:
            chain = chain.pause(hold_s)
        chain.key_up(key).perform()

    def camera_digest(self):
        """A digest of the head camera canvas's pixels (changes when the image does)."""
        return self.driver.execute_script("""
            const c = document.getElementById('camera');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let h = 0, sum = 0;
            for (let i = 0; i < d.length; i += 4) { h = (h * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) >>> 0; sum += d[i]; }
            return [h, sum / (d.length / 4)];""")

    def network_urls(self):
        """Every URL the page requested so far (from the DevTools performance log)."""
        for entry in self.driver.get_log("performance"):
            m = json.loads(entry["message"])["message"]
            if m.get("method") in ("Network.requestWillBeSent", "Network.webSocketCreated"):
                p = m["params"]
                self.requests.append(p["request"]["url"] if "request" in p else p["url"])
        return self.requests

    def quit(self):
        try:
            self.driver.quit()
        finally:
            shutil.rmtree(self.profile, ignore_errors=True)


def ws_connect(url, timeout=5.0):
    import websocket
    return websocket.create_connection(url, timeout=timeout)


def frame_header(data):
    """The frame message's header (stages/navigate/frame_message.hpp)."""
    magic, frame, last_seq, width, height, sim_time = struct.unpack_from("<4sIQHH4xd", data)
    if magic != b"EPF1":
        raise ValueError("not a frame message")
    return {"frame": frame, "last_seq": last_seq, "width": width, "height": height, "sim_time": sim_time}
