#!/usr/bin/python3
"""Peer test: VTK's own XML reader reads the .vtp trajectory endoproto-simulate writes.

The paper's Figure 4 run (samples/designs/fig4-15-links.json, every joint ordered 10 degrees,
base held) is written twice, as .csv and as .vtp; the run is deterministic, so the two files
hold the same samples. VTK must find, in the .vtp:
  - samples x (N + 1) points and samples x N two-point line cells (link j of sample s from
    point s (N + 1) + j - 1 to the next);
  - the cell arrays time_s, sample, link, joint_angle_deg, contact_force_N, insertion_mm and the
    point array time_s equal to the CSV's values (1e-12: both are written as doubles);
  - the points where an independent forward kinematics puts them (numpy, from the CSV's angles:
    base at the origin with identity axes, joint 1 at z = insertion, joint i about x of link
    i-1 for odd i and y for even i, each link L_i along its z), within 1e-9 mm;
  - the field string SPACE = LPS.
"""
import argparse
import csv
import os
import subprocess
import sys

import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

failures = []


def check(condition, what):
    if not condition:
        failures.append(what)
        print("FAIL:", what)


def rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    exe = os.path.join(args.bin, "endoproto-simulate")
    if not os.path.exists(exe):
        print("SKIP: endoproto-simulate is not built")
        return 0
    os.makedirs(args.work, exist_ok=True)
    top = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    design = os.path.join(top, "samples", "designs", "fig4-15-links.json")
    lengths = [10.0] * 15  # the design's link lengths, mm
    outs = {}
    for ext in ("csv", "vtp"):
        outs[ext] = os.path.join(args.work, "fig4." + ext)
        subprocess.run([exe, "--step-order", "10", "--design", design, "--integrator", "semi-implicit",
                        "--dt", "1e-4", "--duration", "0.5", "--sample-period", "0.01", "--out", outs[ext]],
                       check=True)

    with open(outs["csv"]) as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    header, values = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
    N = (len(header) - 2) // 2
    S = values.shape[0]
    time, insertion = values[:, 0], values[:, 1]
    angles, forces = values[:, 2:2 + N], values[:, 2 + N:2 + 2 * N]
    check(N == 15 and S == 51, f"CSV: {N} links, {S} samples (expected 15 and 51)")

    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(outs["vtp"])
    reader.Update()
    pd = reader.GetOutput()
    check(pd.GetNumberOfPoints() == S * (N + 1), f"points {pd.GetNumberOfPoints()} != {S * (N + 1)}")
    check(pd.GetNumberOfLines() == S * N, f"lines {pd.GetNumberOfLines()} != {S * N}")
    if failures:
        return 1
    pts = vtk_to_numpy(pd.GetPoints().GetData()).astype(np.float64)
    conn = vtk_to_numpy(pd.GetLines().GetConnectivityArray()).reshape(-1, 2)
    expect_conn = np.array([[s * (N + 1) + j, s * (N + 1) + j + 1] for s in range(S) for j in range(N)])
    check(np.array_equal(conn, expect_conn), "line connectivity is not link j from point j-1 to j")

    cd = pd.GetCellData()
    def cell(name):
        a = cd.GetArray(name)
        check(a is not None, f"cell array {name} missing")
        return vtk_to_numpy(a).astype(np.float64) if a is not None else None
    per_cell = {
        "time_s": np.repeat(time, N),
        "sample": np.repeat(np.arange(S), N),
        "link": np.tile(np.arange(1, N + 1), S),
        "joint_angle_deg": angles.reshape(-1),
        "contact_force_N": forces.reshape(-1),
        "insertion_mm": np.repeat(insertion, N),
    }
    for name, want in per_cell.items():
        got = cell(name)
        if got is not None:
            check(got.shape == want.shape and np.max(np.abs(got - want)) <= 1e-12, f"cell array {name} differs from the CSV")
    pt_time = pd.GetPointData().GetArray("time_s")
    check(pt_time is not None and np.max(np.abs(vtk_to_numpy(pt_time) - np.repeat(time, N + 1))) <= 1e-12,
          "point array time_s")
    space = pd.GetFieldData().GetAbstractArray("SPACE")
    check(space is not None and space.GetValue(0) == "LPS", "field SPACE is not LPS")

    # Independent forward kinematics from the CSV's angles.
    worst = 0.0
    for s in range(S):
        R = np.eye(3)
        p = np.array([0.0, 0.0, insertion[s]])
        expect = [p.copy()]
        for i in range(1, N + 1):
            R = R @ rot("x" if i % 2 == 1 else "y", np.radians(angles[s, i - 1]))
            p = p + R @ np.array([0.0, 0.0, lengths[i - 1]])
            expect.append(p.copy())
        worst = max(worst, np.max(np.abs(pts[s * (N + 1):(s + 1) * (N + 1)] - np.array(expect))))
    print(f"joint points against the independent forward kinematics: worst {worst:.3e} mm")
    check(worst <= 1e-9, f"joint points off by {worst} mm")
    # The run bends the chain: the check above is not on a straight line only.
    check(np.max(np.abs(angles[-1])) > 5.0, "the run did not bend the chain")
    if failures:
        print(f"{len(failures)} failure(s)")
        return 1
    print("trajectory .vtp: VTK reads what the CSV holds, geometry as the forward kinematics")
    return 0


if __name__ == "__main__":
    sys.exit(main())
