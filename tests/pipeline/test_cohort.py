#!/usr/bin/python3
"""scripts/cohort on a 3-case table of tiny phantom cases, locally with make (and see
test_cohort_slurm.py for the same cohort as a Slurm job array):
  1. the first call builds the three cases: each case's artefacts are those `make -C pipeline`
     builds for it alone (its `make list`), its record says exit 0, cohort.html has one row per
     case linking its report.html, and cohort.png is a PNG;
  2. a second call runs nothing (every case up to date, no artefact rewritten), nor does one with
     a launcher (OPT_LAUNCH=env: in no parameter stamp), which make -n puts before the optimiser;
  3. a changed row (another optimiser target) reruns that case only, from its optimisation on,
     its optimiser under OPT_LAUNCH=env;
  4. a row whose scan is missing fails: exit 1, its record gives make's exit code, its row in
     cohort.html is marked failed with make's error line; the other cases are not rerun;
  5. a bad table (an unknown column, a seed of two numbers) is refused with exit 1 and one line
     naming the file, the column and the row's line, writing nothing;
  6. a folder cohort takes its *.mk files as cases, named after them.

  test_cohort.py --bin BUILD/bin --work DIR
It leaves the cohort built in DIR/local, the fixture of test_cohort_slurm.py.
"""
import argparse
import json
import os
import subprocess
import sys
import time

TOP = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.dirname(__file__))
from cohort_fixture import TINY, artefacts, cohort, write_table  # noqa: E402


def check_first_build(out, r, failures):
    if r.returncode != 0:
        failures.append(f"first call exited {r.returncode}")
    for name in ("s1", "s2", "y1"):
        listing = subprocess.run(["make", "-C", os.path.join(TOP, "pipeline"), "--no-print-directory", f"CASE={name}",
                                  f"CASE_FILE={out}/cohort/cases/{name}.mk", f"OUT={out}/{name}", *TINY, "list"],
                                 capture_output=True, text=True).stdout.split()
        missing = [f for f in listing if not os.path.exists(f)]
        if not listing or missing:
            failures.append(f"case {name}: artefacts missing after the cohort's build: {missing or 'no listing'}")
        with open(os.path.join(out, "cohort", "status", name + ".json")) as f:
            record = json.load(f)
        if record["exit"] != 0 or record["slurm_task"] != "":
            failures.append(f"case {name}: record {record}, expected exit 0 and no Slurm task")
    page = open(os.path.join(out, "cohort.html")).read()
    for name in ("s1", "s2", "y1"):
        if f'<a href="{name}/report.html">{name}</a>' not in page:
            failures.append(f"cohort.html has no link to {name}/report.html")
    if page.count("<tr>") != 1 + 3:  # header row, then one per case
        failures.append(f"cohort.html: {page.count('<tr>') - 1} case rows, expected 3")
    with open(os.path.join(out, "cohort.png"), "rb") as f:
        if f.read(8) != b"\x89PNG\r\n\x1a\n":
            failures.append("cohort.png is not a PNG")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    work = os.path.abspath(a.work)
    out = os.path.join(work, "local")
    subprocess.run(["rm", "-rf", work], check=True)
    os.makedirs(work)
    table = write_table(work)
    failures, seconds = [], {}

    # 1. The first build.
    t0 = time.monotonic()
    r = cohort(a.bin, table, out, "--jobs", "2")
    seconds["first build"] = time.monotonic() - t0
    check_first_build(out, r, failures)
    built = artefacts(out)

    # 2. Nothing to do.
    t0 = time.monotonic()
    r = cohort(a.bin, table, out, "--jobs", "2")
    seconds["no-op"] = time.monotonic() - t0
    if r.returncode != 0 or "3 up to date, 0 to run" not in r.stdout:
        failures.append(f"second call: exit {r.returncode}, expected every case up to date:\n{r.stdout}")
    if artefacts(out) != built:
        failures.append("second call rewrote artefacts")
    if "3 up to date" not in open(os.path.join(out, "cohort.html")).read():
        failures.append("cohort.html after the second call does not say 3 up to date")

    # 2b. OPT_LAUNCH is in no stamp: a launcher reruns nothing; it does go before the optimiser.
    r = cohort(a.bin, table, out, "OPT_LAUNCH=env")
    if r.returncode != 0 or "3 up to date, 0 to run" not in r.stdout:
        failures.append(f"OPT_LAUNCH=env: exit {r.returncode}, expected every case up to date:\n{r.stdout}")
    dry = subprocess.run(["make", "-C", os.path.join(TOP, "pipeline"), "-n", "CASE=s1",
                          f"CASE_FILE={out}/cohort/cases/s1.mk", f"OUT={out}/s1", f"BIN={a.bin}", *TINY,
                          "GA_ARGS=--population 8 --generations 3 --seed 1", "OPT_LAUNCH=mpirun -np 2"],
                         capture_output=True, text=True).stdout
    if f"mpirun -np 2 {a.bin}/endoproto-optimise --level 1" not in dry:
        failures.append(f"make -n with OPT_LAUNCH='mpirun -np 2' does not launch the optimiser with it:\n{dry}")

    # 3. A changed row reruns its case only, from the stage the change reaches: another
    #    optimiser target reruns the optimisation and what follows it, not the duct.
    #    It runs under a launcher (OPT_LAUNCH=env), which the Slurm test shows changes no result.
    write_table(work, s2_target_branch="0")
    t0 = time.monotonic()
    r = cohort(a.bin, table, out, "--jobs", "2", "OPT_LAUNCH=env")
    seconds["one changed case"] = time.monotonic() - t0
    after = artefacts(out)
    changed = sorted({k.split(os.sep)[0] for k in after if built.get(k) != after[k]})
    if r.returncode != 0 or "2 up to date, 1 to run: s2" not in r.stdout or changed != ["s2"]:
        failures.append(f"changed row s2: exit {r.returncode}, rewrote cases {changed}:\n{r.stdout}")
    if f"optimise-1.s env {a.bin}/endoproto-optimise" not in open(os.path.join(out, "cohort", "logs", "s2.log")).read():
        failures.append("s2's optimiser did not run under OPT_LAUNCH=env (its make log)")
    rewritten = {k for k in after if built.get(k) != after[k]}
    if "s2/opt/level1.json" not in rewritten or "s2/report.html" not in rewritten or "s2/volume.mha" in rewritten \
            or "s2/centreline.vtp" in rewritten:
        failures.append(f"s2's new target rewrote {sorted(rewritten)}: expected its optimisation and report, "
                        "not its volume or centreline")

    # 4. A failing case: the scan is missing.
    write_table(work, s2_target_branch="0", extra_row={"name": "bad", "kind": "scan", "input": "missing-scan.mha"})
    before = artefacts(out)
    r = cohort(a.bin, table, out, "--jobs", "2")
    with open(os.path.join(out, "cohort", "status", "bad.json")) as f:
        record = json.load(f)
    page = open(os.path.join(out, "cohort.html")).read()
    if r.returncode != 1 or "3 up to date, 1 to run: bad" not in r.stdout or record["exit"] != 2:
        failures.append(f"missing scan: exit {r.returncode}, record {record}, expected exit 1 and make's 2:\n{r.stdout}")
    if '<tr class="bad"><td>bad</td><td>failed' not in page or "missing-scan.mha is missing" not in page:
        failures.append("cohort.html does not mark case 'bad' failed with make's error line")
    if artefacts(out) != before:
        failures.append("the failing case's call rewrote the other cases' artefacts")
    write_table(work, s2_target_branch="0")  # back to the three cases the Slurm test takes as reference

    # 5. A bad table.
    bad_table = os.path.join(work, "bad.csv")
    with open(bad_table, "w") as f:
        f.write("name,kind,colour\nx,phantom,red\n")
    r = cohort(a.bin, bad_table, os.path.join(work, "bad"))
    if r.returncode != 1 or "unknown column 'colour'" not in r.stderr or bad_table not in r.stderr \
            or os.path.exists(os.path.join(work, "bad")):
        failures.append(f"bad table: exit {r.returncode}, stderr {r.stderr!r}")
    with open(bad_table, "w") as f:
        f.write("name,kind,seed\nx,phantom,\"1,2\"\n")
    r = cohort(a.bin, bad_table, os.path.join(work, "bad"))
    if r.returncode != 1 or f"{bad_table}, line 2, column seed: expected a point X,Y,Z (mm), got '1,2'" not in r.stderr \
            or os.path.exists(os.path.join(work, "bad")):
        failures.append(f"a two-number seed: exit {r.returncode}, stderr {r.stderr!r} (or its case made)")

    # 6. A folder of case files: each *.mk is a case named after its file, other files are not.
    folder = os.path.join(work, "cases")
    os.makedirs(folder)
    with open(os.path.join(folder, "gone.mk"), "w") as f:
        f.write("CASE_KIND := scan\nINPUT := /nonexistent/scan.mha\n")
    with open(os.path.join(folder, "notes.txt"), "w") as f:
        f.write("not a case\n")
    r = cohort(a.bin, folder, os.path.join(work, "folder"))
    if r.returncode != 1 or "1 case(s), 0 up to date, 1 to run: gone" not in r.stdout:
        failures.append(f"folder cohort: exit {r.returncode}, expected the one case 'gone' to run and fail:\n{r.stdout}")

    for f in failures:
        print("FAIL:", f)
    if failures:
        sys.exit(1)
    print("cohort (local): " + ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items()))


if __name__ == "__main__":
    main()
