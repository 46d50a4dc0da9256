#!/usr/bin/python3
"""Every sample case's simulations, as the case defines them (samples/cases/CASE.mk: its duct,
design, controllers and push), made by the pipeline up to the simulation reports:
  - every run ends without a divergence (make exits 0);
  - the push reaches its depth: at least 95 % of speed x duration (the base ramps up in 0.05 s),
    or, in a case with a target (--target in SIM_ARGS), the run stops at the target;
  - in a case with a target, the follow controller reaches it (it plans along the centreline to
    it: the Y case's target lies in the thinner branch, which a pushed passive chain misses);
  - the follow controller keeps the penetration under 0.05 mm (the specification's figure);
  - in a case with a moving duct (DUCT_MOTION) and the three controllers, the paper's argument:
    in the moving duct the agents keep the peak and the mean contact force at least 30 % below
    follow's and passive's, and follow's peak and mean are higher than in the still duct.
The runs' figures are printed.

  test_case_simulations.py --bin BUILD/bin --work DIR --shared-data DATA CASE...
A case whose input volume is missing (the aorta without DATA/vmtk-aorta) is skipped; exit 77
when every case is.
"""
import argparse
import json
import os
import re
import shlex
import subprocess
import sys

TOP = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def case_settings(case):
    """The case file's `NAME := value` lines."""
    settings = {}
    with open(os.path.join(TOP, "samples", "cases", case + ".mk")) as f:
        for line in f:
            m = re.match(r"^([A-Z0-9_]+)\s*:=\s*(.*)$", line.strip())
            if m:
                settings[m.group(1)] = m.group(2)
    return settings


def flag(args_text, name):
    words = shlex.split(args_text)
    return float(words[words.index(name) + 1])


def moving_story(case, controllers, still_paths, moving_paths):
    """The paper's argument on the case's moving duct (see the docstring); the failures."""
    still = {c: json.load(open(p)) for c, p in zip(controllers, still_paths)}
    moving = {c: json.load(open(p)) for c, p in zip(controllers, moving_paths)}
    for c, rep in moving.items():
        print(f"[{case} {c:<7} moving] reached {rep['reached_depth_mm']:.1f} mm | contact force max "
              f"{rep['max_contact_force_N']:.4f} N mean {rep['mean_contact_force_N']:.5f} N | penetration max "
              f"{rep['max_penetration_mm']:.4f} mm")
    if not {"passive", "follow", "agents"} <= set(controllers):
        return []
    failures = []
    for key in ("max_contact_force_N", "mean_contact_force_N"):
        for other in ("passive", "follow"):
            if not moving["agents"][key] <= 0.7 * moving[other][key]:
                failures.append(f"[{case} moving] agents' {key} {moving['agents'][key]:.5f} N, not at most 0.7 of "
                                f"{other}'s {moving[other][key]:.5f} N")
        if not moving["follow"][key] > still["follow"][key]:
            failures.append(f"[{case} moving] follow's {key} {moving['follow'][key]:.5f} N, not above the still "
                            f"duct's {still['follow'][key]:.5f} N")
    return failures


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--shared-data", required=True)
    ap.add_argument("cases", nargs="+")
    a = ap.parse_args()
    failures, ran = [], 0
    for case in a.cases:
        s = case_settings(case)
        if "INPUT" in s:
            volume = s["INPUT"].replace("$(SHARED_DATA)", a.shared_data)
            if not os.path.exists(volume):
                print(f"[{case}] skipped: {volume} is missing")
                continue
        ran += 1
        out = os.path.join(a.work, case)
        controllers = s["CONTROLLERS"].split()
        targets = [os.path.join(out, "sim", c + ".json") for c in controllers]
        moving = [os.path.join(out, "sim", c + "-moving.json") for c in controllers] if s.get("DUCT_MOTION") else []
        cmd = ["make", "-C", os.path.join(TOP, "pipeline"), "--no-print-directory", f"CASE={case}",
               f"BIN={a.bin}", f"OUT={out}", f"SHARED_DATA={a.shared_data}", *targets, *moving]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            failures.append(f"[{case}] make exited {r.returncode}: {r.stderr.strip().splitlines()[-3:]}")
            continue
        depth = flag(s["SIM_ARGS"], "--insertion-speed") * flag(s["SIM_ARGS"], "--duration")
        has_target = any(w == "--target" or w.startswith("--target=") for w in shlex.split(s["SIM_ARGS"]))
        for c, path in zip(controllers, targets):
            rep = json.load(open(path))
            print(f"[{case} {c:<7}] reached {rep['reached_depth_mm']:.1f} mm of {depth:.1f} | contact force max "
                  f"{rep['max_contact_force_N']:.4f} N mean {rep['mean_contact_force_N']:.5f} N | penetration max "
                  f"{rep['max_penetration_mm']:.4f} mm | deviation max {rep['max_centreline_deviation_mm']:.2f} mm | "
                  f"SMA {rep['sma_energy_J']:.3f} J" +
                  (f" | target {'reached' if rep['reached_target'] else 'missed'}" if has_target else ""))
            if c == "follow" and has_target and not rep["reached_target"]:
                failures.append(f"[{case} follow] missed the target (closest {rep['closest_approach_mm']:.1f} mm)")
            if rep["reached_depth_mm"] < 0.95 * depth and not (has_target and rep["reached_target"]):
                failures.append(f"[{case} {c}] reached {rep['reached_depth_mm']:.1f} mm, under 95 % of {depth:.1f} mm")
            if c == "follow" and not rep["max_penetration_mm"] < 0.05:
                failures.append(f"[{case} follow] penetration {rep['max_penetration_mm']:.4f} mm, not under 0.05 mm")
        if moving:
            failures += moving_story(case, controllers, targets, moving)
    for f in failures:
        print("FAIL:", f)
    if failures:
        return 1
    return 0 if ran else 77


if __name__ == "__main__":
    sys.exit(main())
