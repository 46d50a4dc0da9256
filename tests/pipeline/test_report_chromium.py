#!/usr/bin/python3
"""Opens a case's report.html in headless Chromium, with no network, and checks that every image
loads (complete, naturalWidth > 0) and that the page refers to nothing outside its folder.

  test_report_chromium.py --work DIR      (the folder test_pipeline_make.py ran the pipeline in)

Exits 77 (skipped) with a message when Chromium is not installed (Debian: apt-get install chromium).
"""
import argparse
import html.parser
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

CHECK = """<script>
window.addEventListener('load', () => {
  const images = Array.from(document.images);
  const bad = images.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.getAttribute('src'));
  document.body.setAttribute('data-image-check', JSON.stringify({count: images.length, bad: bad}));
});
</script>"""


class Refs(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs = []

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k in ("src", "href") and v:
                self.refs.append(v)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium:
        print("SKIP: chromium is not installed (scripts/install-deps installs Debian's chromium)")
        sys.exit(77)
    out = os.path.join(os.path.abspath(args.work), "out")
    report = os.path.join(out, "report.html")
    if not os.path.isfile(report):
        sys.exit(f"FAIL: {report} missing (test_pipeline_make.py makes it)")
    page = open(report).read()

    failures = []
    refs = Refs()
    refs.feed(page)
    for r in refs.refs:
        if re.match(r"^[a-z]+:", r) or r.startswith("/") or ".." in r.split("/"):
            failures.append(f"reference outside the report's folder: {r}")
        elif not r.startswith("#") and not os.path.isfile(os.path.join(out, r)):
            failures.append(f"referenced file missing: {r}")

    # The check runs in a copy beside the report, so that relative paths resolve the same way.
    probe = os.path.join(out, ".report-check.html")
    with open(probe, "w") as f:
        f.write(page.replace("</body>", CHECK + "</body>"))
    profile = tempfile.mkdtemp(prefix="endoproto-chromium-")
    try:
        cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
               f"--user-data-dir={profile}", "--host-resolver-rules=MAP * ~NOTFOUND",
               "--virtual-time-budget=10000", "--dump-dom", "file://" + probe]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
        os.remove(probe)
    m = re.search(r'data-image-check="([^"]*)"', r.stdout)
    if r.returncode != 0 or not m:
        sys.stderr.write(r.stderr[-2000:])
        sys.exit(f"FAIL: chromium exited {r.returncode} without the image check in the DOM")
    result = json.loads(html.unescape(m.group(1)))
    if result["count"] == 0:
        failures.append("the report has no image")
    for b in result["bad"]:
        failures.append(f"image did not load: {b}")
    for f in failures:
        print("FAIL:", f)
    if failures:
        sys.exit(1)
    print(f"chromium: all {result['count']} images of {report} loaded")


if __name__ == "__main__":
    main()
