"""The tiny cohort of test_cohort.py and test_cohort_slurm.py: three phantom cases (two S-tubes,
a Y) at 1 mm voxels, level 1 only, the passive controller for 0.5 s, no 3D pictures: a few
seconds each."""
import csv
import io
import os
import subprocess

TOP = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
COHORT = os.path.join(TOP, "scripts", "cohort")
# Every case's make gets these (they override the case files).
TINY = ["LEVELS=1", "CONTROLLERS=passive", "SIM_ARGS=--duration 0.5 --insertion-speed 8",
        "GA_ARGS=--population 8 --generations 2 --seed 1", "ENDOSCOPE_EVERY=1000", "OVERVIEW=no", "SNAPSHOTS=no",
        "SLICE_POINTS=arc:0.5"]
S_TUBE = "--shape s-tube --size 48,48,64 --spacing 1 --noise 20"


def write_table(work, s2_target_branch="", extra_row=None):
    """work/cohort.csv, rewritten only when its text changes: s1 and s2 start from the sample case
    s-tube, y1 is a row of its own; extra_row ({column: value}) adds a fourth case."""
    header = ["name", "base", "kind", "phantom", "input", "design", "target_branch"]
    rows = [{"name": "s1", "base": "s-tube", "phantom": f"{S_TUBE} --radius 4 --seed 1"},
            {"name": "s2", "base": "s-tube", "phantom": f"{S_TUBE} --radius 3.5 --seed 2",
             "target_branch": s2_target_branch},
            {"name": "y1", "kind": "phantom", "design": "$(TOP)/samples/designs/short-10-links.json",
             "phantom": "--shape y-bifurcation --size 64,64,80 --spacing 1 --radius 5 --radius2 4 --radius3 3 --seed 3",
             "target_branch": "1"}] + ([extra_row] if extra_row else [])
    text = io.StringIO()
    text.write("# a tiny cohort\n")
    w = csv.DictWriter(text, header, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    path = os.path.join(work, "cohort.csv")
    if not os.path.isfile(path) or open(path).read() != text.getvalue():
        with open(path, "w") as f:
            f.write(text.getvalue())
    return path


def cohort(bin_dir, table, out, *args):
    return subprocess.run([COHORT, table, "--out", out, "--bin", bin_dir, *args, *TINY],
                          capture_output=True, text=True)


def artefacts(out):
    """Modification times of every case's artefacts (the cohort's own files left out)."""
    found = {}
    for root, _, files in os.walk(out):
        rel_root = os.path.relpath(root, out)
        if rel_root.split(os.sep)[0] == "cohort":
            continue
        for f in files:
            rel = os.path.normpath(os.path.join(rel_root, f))
            if rel.startswith("cohort."):
                continue
            found[rel] = os.stat(os.path.join(root, f)).st_mtime_ns
    return found
