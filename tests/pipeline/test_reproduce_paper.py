#!/usr/bin/python3
"""scripts/reproduce-paper on its reduced budget (--quick: small ducts, short pushes, tiny GA runs):
  1. it exits 0 and writes DIR/index.html;
  2. the page's table has a row for each of the paper's results (Figures 3, 4, 6, 8, the follow-up
     statement, the moving-duct row and levels 2 and 3), each with one verdict of
     holds | does not hold | not available, and every picture it links exists;
  3. a second run is incremental: every step is up to date and nothing but the page is rewritten.
Quick figures are not the paper's, so the verdicts' values are not checked here (the full run
measures them: README, "Reproducing the paper").

  test_reproduce_paper.py --bin BUILD/bin --work DIR
"""
import argparse
import html.parser
import os
import subprocess
import sys

TOP = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
ROWS = ["Figure 3", "Figure 4", "follow-up", "Figure 6", "Figure 6, under motion", "Figure 8", "level 2", "level 3"]
VERDICTS = {"holds", "does not hold", "not available"}


class Table(html.parser.HTMLParser):
    """The first table's rows (cell texts) and every img src."""

    def __init__(self):
        super().__init__()
        self.rows, self.images, self.tables, self.cell = [], [], 0, None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables += 1
        elif tag == "tr" and self.tables == 1:
            self.rows.append([])
        elif tag == "td" and self.tables == 1:
            self.cell = ""
        elif tag == "img":
            self.images.append(dict(attrs)["src"])

    def handle_endtag(self, tag):
        if tag == "td" and self.cell is not None:
            self.rows[-1].append(self.cell.strip())
            self.cell = None

    def handle_data(self, data):
        if self.cell is not None:
            self.cell += data


def run(args, out):
    cmd = [os.path.join(TOP, "scripts", "reproduce-paper"), "--quick", "--bin", args.bin, "--out", out]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"FAIL: {' '.join(cmd)} exited {r.returncode}: {r.stderr.strip()}")
    return r.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    out = os.path.join(a.work, "paper")
    print(run(a, out), end="")
    index = os.path.join(out, "index.html")
    t = Table()
    with open(index) as f:
        t.feed(f.read())
    failures = []
    rows = [r for r in t.rows if r]
    names = [r[0] for r in rows]
    if names != ROWS:
        failures.append(f"rows {names}, expected {ROWS}")
    for r in rows:
        if len(r) != 5 or r[3] not in VERDICTS:
            failures.append(f"row {r[:1]}: verdict {r[3:4]}, not one of {sorted(VERDICTS)}")
    for src in t.images:
        if not os.path.isfile(os.path.join(out, src)):
            failures.append(f"picture {src} is missing")
    if not t.images:
        failures.append("the page links no picture")
    # The second run: nothing to do but the page.
    before = {p: os.stat(p).st_mtime_ns for p in (os.path.join(d, f) for d, _, fs in os.walk(out) for f in fs)}
    run(a, out)
    changed = sorted(os.path.relpath(p, out) for p, m in before.items()
                     if os.path.exists(p) and os.stat(p).st_mtime_ns != m)
    expected = {"index.html"}
    if not set(changed) <= expected:
        failures.append(f"a second run rewrote {changed}")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
