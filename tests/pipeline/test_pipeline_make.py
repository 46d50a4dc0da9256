#!/usr/bin/python3
"""The pipeline's dependency graph, checked by running it.

On the sample case s-tube (with a shorter push and GA budget, given on the command line):
  1. make -j2 builds every artefact and report.html;
  2. a second make has nothing to do (make -q says up to date, make -n prints no command);
  3. with other level-1 GA settings, make -n prints exactly the optimiser's three levels and what
     depends on them (the optimised design's simulation, the convergence and joint plots, the
     report), and the dry run leaves the parameter stamps untouched;
  4. running it rewrites exactly those artefacts (modification times), and make is again a no-op;
  5. the case's moving duct (DUCT_MOTION) gave sim/<controller>-moving.{csv,json} and their
     renders (pictures/endoscope-<controller>-moving/, snapshots-<controller>-moving.png), and
     another specification file makes make -n print exactly the three moving runs, their six
     renders and the report.

  test_pipeline_make.py --bin BUILD/bin --work DIR
The report it leaves in DIR/out/report.html is the fixture of test_report_chromium.py.
"""
import argparse
import os
import shutil
import subprocess
import sys

TOP = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
FAST = ["SIM_ARGS=--duration 1.5 --insertion-speed 8",
        "ENDOSCOPE_EVERY=50", "SNAPSHOT_TIMES=0.5,1.5"]
GA_A = "GA_ARGS=--population 8 --generations 3 --seed 1"
GA_B = "GA_ARGS=--population 8 --generations 4 --seed 1"


def make(args, out, *extra, check=True):
    cmd = ["make", "-C", os.path.join(TOP, "pipeline"), "--no-print-directory", "CASE=s-tube",
           f"BIN={args.bin}", f"OUT={out}", *FAST, *extra]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if check and r.returncode != 0:
        sys.stdout.write(r.stdout)
        sys.stderr.write(r.stderr)
        sys.exit(f"FAIL: {' '.join(cmd)} exited {r.returncode}")
    return r


def commands(dry_run_output):
    """The programs and scripts a dry run would start, one name per command line."""
    names = []
    for line in dry_run_output.replace("\\\n", " ").splitlines():
        words = line.split()
        if not words or words[0].startswith(("make", "mkdir", "cd", "touch", "rm", "#")):
            continue
        if words[0].endswith("/timed"):
            words = words[2:]
        if words and words[0].endswith("python3"):
            words = words[1:]
        if words:
            names.append(os.path.basename(words[0]))
    return names


def artefacts(out):
    found = {}
    for root, _, files in os.walk(out):
        for f in files:
            path = os.path.join(root, f)
            rel = os.path.relpath(path, out)
            if rel.startswith(("params" + os.sep, "timings" + os.sep)):
                continue
            found[rel] = os.stat(path).st_mtime_ns
    return found


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    out = os.path.join(os.path.abspath(args.work), "out")
    failures = []

    # 1. Everything, in parallel, from scratch.
    subprocess.run(["rm", "-rf", out], check=True)
    make(args, out, GA_A, "-j2")
    for name in ["volume.mha", "mask.nrrd", "mesh.vtp", "grid.nrrd", "centreline.vtp", "sim/passive.csv",
                 "sim/follow.csv", "sim/agents.csv", "opt/level1.json", "opt/level1-history.csv",
                 "opt/level2.json", "opt/level3.json", "opt/level3-history.csv", "sim/optimised.csv",
                 "pictures/slices/slices.json", "pictures/joints-follow.png", "pictures/joints-agents.png",
                 "pictures/convergence-1.png", "pictures/convergence-3.png", "report.html",
                 "sim/passive-moving.csv", "sim/follow-moving.json", "sim/agents-moving.json",
                 "pictures/endoscope-follow-moving.txt", "pictures/snapshots-agents-moving.png"]:
        if not os.path.isfile(os.path.join(out, name)):
            failures.append(f"artefact {name} missing after make")

    # 2. A second make does nothing.
    if make(args, out, GA_A, "-q", check=False).returncode != 0:
        failures.append("make -q after a successful make: not up to date")
    again = commands(make(args, out, GA_A, "-n").stdout)
    if again:
        failures.append(f"make -n after a successful make would run {again}")

    # 3. Other level-1 GA settings: the dry run names the optimiser and its dependents only: the
    #    three levels (each starts from the one before), their plots, the optimised design's run.
    stamp = os.path.join(out, "params", "optimise-1")
    stamp_before = (open(stamp).read(), os.stat(stamp).st_mtime_ns)
    dry = commands(make(args, out, GA_B, "-n").stdout)
    expected = sorted(["endoproto-optimise"] * 3 + ["plot-convergence"] * 3 +
                      ["endoproto-simulate", "plot-joints", "make-report"])
    if sorted(dry) != expected:
        failures.append(f"make -n with new GA settings would run {sorted(dry)}, expected {expected}")
    if (open(stamp).read(), os.stat(stamp).st_mtime_ns) != stamp_before:
        failures.append("make -n rewrote the GA parameter stamp")
    if commands(make(args, out, GA_A, "-n").stdout):
        failures.append("after a dry run with other GA settings, the old settings are no longer up to date")

    # 4. The real run rewrites exactly those artefacts.
    before = artefacts(out)
    make(args, out, GA_B, "-j2")
    after = artefacts(out)
    changed = sorted(k for k in after if before.get(k) != after[k])
    allowed_prefixes = ("opt/level", "sim/optimised.", "pictures/convergence-", "pictures/joints-optimised.png",
                        "report.html", "pictures/report-")
    unexpected = [k for k in changed if not k.startswith(allowed_prefixes)]
    if unexpected:
        failures.append(f"new GA settings rewrote artefacts outside the optimiser's dependents: {unexpected}")
    for k in ["opt/level1.json", "opt/level1-history.csv", "opt/level3.json", "sim/optimised.csv", "report.html"]:
        if k not in changed:
            failures.append(f"new GA settings did not rewrite {k}")
    if make(args, out, GA_B, "-q", check=False).returncode != 0:
        failures.append("make -q after the rerun: not up to date")

    # 5. Another duct-motion specification (the same motion in another file): the moving runs and
    #    their renders only.
    other_motion = os.path.join(os.path.abspath(args.work), "motion.json")
    shutil.copyfile(os.path.join(TOP, "samples", "motions", "breathing-z-10mm.json"), other_motion)
    dry = commands(make(args, out, GA_B, f"DUCT_MOTION={other_motion}", "-n").stdout)
    expected = sorted(["endoproto-simulate"] * 3 + ["endoproto-render"] * 6 + ["make-report"])
    if sorted(dry) != expected:
        failures.append(f"make -n with another DUCT_MOTION would run {sorted(dry)}, expected {expected}")

    for f in failures:
        print("FAIL:", f)
    if failures:
        sys.exit(1)
    print(f"pipeline: first run, no-op second run, GA change reruns {len(changed)} artefacts "
          f"({', '.join(changed)})")


if __name__ == "__main__":
    main()
