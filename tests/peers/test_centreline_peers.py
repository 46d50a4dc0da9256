#!/usr/bin/python3
"""Peer test: VTK's own XML reader and Python's csv module read the centrelines endoproto writes.

The VMTK centreline of the shared aorta data (RAS, no frame tag) is converted with
endoproto-convert to .vtp (RAS), .csv (LPS) and .mrk.json (LPS); the peers must find the same
polylines, points (within 1e-9 mm: float32 inputs are written as doubles, so they are exact) and
MaximumInscribedSphereRadius values as in the original.
"""
import argparse
import csv
import json
import os
import subprocess
import sys

import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

TOL_MM = 1e-9
failures = []


def check(condition, what):
    if not condition:
        failures.append(what)
        print("FAIL:", what)


def read_polylines(path):
    """[(points (n,3), radii (n,), point ids (n,)) per line cell] as VTK reads them."""
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(path)
    reader.Update()
    pd = reader.GetOutput()
    if pd.GetNumberOfPoints() == 0:
        raise RuntimeError("VTK read no points from " + path)
    pts = vtk_to_numpy(pd.GetPoints().GetData()).astype(np.float64)
    radius_array = pd.GetPointData().GetArray("MaximumInscribedSphereRadius")
    radii = vtk_to_numpy(radius_array).astype(np.float64) if radius_array else None
    lines = []
    cells = pd.GetLines()
    cells.InitTraversal()
    ids = vtk.vtkIdList()
    while cells.GetNextCell(ids):
        idx = [ids.GetId(k) for k in range(ids.GetNumberOfIds())]
        lines.append((pts[idx], radii[idx] if radii is not None else None, idx))
    return lines, pd


def convert(bin_dir, src, dst, *flags):
    exe = os.path.join(bin_dir, "endoproto-convert")
    result = subprocess.run([exe, src, dst, *flags], capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError("endoproto-convert failed: " + result.stderr.strip())
    print(result.stdout.strip())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)

    src = os.path.join(args.data, "vmtk-aorta", "aorta-centerline.vtp")
    original, _ = read_polylines(src)
    check(len(original) == 2, "the VMTK file has 2 polylines (got %d)" % len(original))

    # .vtp, RAS in and out: VTK must read back the same polylines and radii.
    out_vtp = os.path.join(args.work, "cl.vtp")
    convert(args.bin, src, out_vtp, "--input-frame", "ras", "--frame", "ras")
    ours, pd = read_polylines(out_vtp)
    check(len(ours) == len(original), "vtp: %d lines, expected %d" % (len(ours), len(original)))
    for k, ((p0, r0, _), (p1, r1, _)) in enumerate(zip(original, ours)):
        check(p0.shape == p1.shape, "vtp line %d: %s points, expected %s" % (k, p1.shape, p0.shape))
        if p0.shape != p1.shape:
            continue
        err = np.abs(p0 - p1).max()
        check(err <= TOL_MM, "vtp line %d: points differ by %g mm" % (k, err))
        check(r1 is not None, "vtp: MaximumInscribedSphereRadius missing")
        if r1 is not None:
            check(np.array_equal(r0, r1), "vtp line %d: MaximumInscribedSphereRadius differs" % k)
    for name in ("Abscissas", "FrenetTangent"):
        check(pd.GetPointData().GetArray(name) is not None, "vtp: point array %s missing" % name)
    space = pd.GetFieldData().GetAbstractArray("SPACE")
    check(space is not None and space.GetValue(0) == "RAS", "vtp: field data SPACE is not 'RAS'")
    # Abscissas: arc from the common source, so the polyline length at each line's last point.
    arc = vtk_to_numpy(pd.GetPointData().GetArray("Abscissas"))
    for k, ((p0, _, _), (_, _, ids)) in enumerate(zip(original, ours)):
        length = np.linalg.norm(np.diff(p0, axis=0), axis=1).sum()
        last = ids[-1]
        check(abs(arc[last] - length) < 1e-9, "vtp line %d: Abscissas end %g, polyline length %g" % (k, arc[last], length))

    # .csv, LPS out: (x, y, z)_LPS = (-x, -y, z)_RAS.
    out_csv = os.path.join(args.work, "cl.csv")
    convert(args.bin, src, out_csv, "--input-frame", "ras", "--frame", "lps")
    with open(out_csv, newline="") as f:
        first = f.readline()
        check("frame: LPS" in first, "csv: first line does not name the LPS frame: " + first.strip())
        rows = list(csv.DictReader(f))
    branches = {}
    for row in rows:
        branches.setdefault(int(row["branch"]), []).append(row)
    check(sorted(branches) == list(range(len(original))), "csv: branches %s" % sorted(branches))
    for k, (p0, r0, _) in enumerate(original):
        rows_k = branches.get(k, [])
        check(len(rows_k) == len(p0), "csv branch %d: %d rows, expected %d" % (k, len(rows_k), len(p0)))
        if len(rows_k) != len(p0):
            continue
        check([int(r["index"]) for r in rows_k] == list(range(len(p0))), "csv branch %d: index not 0..n-1" % k)
        lps = np.array([[float(r["x_mm"]), float(r["y_mm"]), float(r["z_mm"])] for r in rows_k])
        expected = p0 * np.array([-1.0, -1.0, 1.0])
        err = np.abs(lps - expected).max()
        check(err <= TOL_MM, "csv branch %d: LPS points differ from (-x,-y,z)_RAS by %g mm" % (k, err))
        radii = np.array([float(r["radius_mm"]) for r in rows_k])
        check(np.array_equal(radii, r0), "csv branch %d: radius_mm differs from MaximumInscribedSphereRadius" % k)

    # .mrk.json: Slicer's schema fields, one Curve per polyline.
    out_mrk = os.path.join(args.work, "cl.mrk.json")
    convert(args.bin, src, out_mrk, "--input-frame", "ras")
    with open(out_mrk) as f:
        mrk = json.load(f)
    check(len(mrk["markups"]) == len(original), "mrk.json: %d markups" % len(mrk["markups"]))
    for k, (m, (p0, _, _)) in enumerate(zip(mrk["markups"], original)):
        check(m["type"] == "Curve" and m["coordinateSystem"] == "LPS", "mrk.json markup %d: type/frame" % k)
        pos = np.array([cp["position"] for cp in m["controlPoints"]])
        check(pos.shape == p0.shape and np.abs(pos - p0 * np.array([-1.0, -1.0, 1.0])).max() <= TOL_MM,
              "mrk.json markup %d: control points differ" % k)

    if failures:
        print("%d check(s) failed" % len(failures))
        return 1
    print("all centreline peer checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
