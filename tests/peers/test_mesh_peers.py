#!/usr/bin/python3
"""Peer test of endoproto's mesh files against VTK 9.1's own readers and writers.

Truth: the real VMTK surface aorta-surface.vtp (RAS, float32 points) as VTK reads it.
1. Our writers: endoproto-convert turns it into .vtp/.stl/.ply/.obj/.vtk; vtkXMLPolyDataReader,
   vtkSTLReader, vtkPLYReader, vtkOBJReader and vtkPolyDataReader must find the same points (nearest-neighbour
   distance 0 up to 1e-6 mm for the double formats, 1e-4 mm for float32 STL) and the same
   oriented triangles. Written in LPS (the default --frame), the points are the original's with
   x and y negated, and the .vtp says so in its FieldData string array SPACE.
2. Our readers: VTK writes the surface in each of its XML encodings (ascii, base64, appended raw
   and base64, zlib or not, big endian, UInt64 headers), as STL/PLY/OBJ and as legacy VTK (file
   versions 4.2 and 5.1, ascii and binary, polygons and triangle strips); endoproto-convert
   reads each back into a .vtp that must again equal the original.

Usage: test_mesh_peers.py --bin BUILD/bin --data SHARED_DATA --work SCRATCH_DIR
"""
import argparse
import os
import shutil
import subprocess
import sys

import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

FAILURES = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        FAILURES.append(what)


def read(path):
    ext = os.path.splitext(path)[1].lower()
    reader = {".vtp": vtk.vtkXMLPolyDataReader, ".stl": vtk.vtkSTLReader,
              ".ply": vtk.vtkPLYReader, ".obj": vtk.vtkOBJReader, ".vtk": vtk.vtkPolyDataReader}[ext]()
    reader.SetFileName(path)
    reader.Update()
    return reader.GetOutput()


def points(pd):
    return vtk_to_numpy(pd.GetPoints().GetData()).astype(np.float64)


def triangles(pd):
    polys = pd.GetPolys()
    offsets = vtk_to_numpy(polys.GetOffsetsArray())
    assert np.all(np.diff(offsets) == 3), "non-triangle cells"
    return vtk_to_numpy(polys.GetConnectivityArray()).reshape(-1, 3)


def nearest(reference, query):
    """Index of, and distance to, the nearest reference point of each query point."""
    try:
        from scipy.spatial import cKDTree
        dist, index = cKDTree(reference).query(query)
        return index, dist
    except ImportError:
        pass
    pts = vtk.vtkPoints()
    for p in reference:
        pts.InsertNextPoint(p.tolist())
    ds = vtk.vtkPolyData()
    ds.SetPoints(pts)
    locator = vtk.vtkKdTreePointLocator()
    locator.SetDataSet(ds)
    locator.BuildLocator()
    index = np.array([locator.FindClosestPoint(q.tolist()) for q in query])
    return index, np.linalg.norm(reference[index] - query, axis=1)


def canonical(tris):
    """Triangles as rotation-normalised tuples (orientation kept), as a sorted array."""
    tris = np.asarray(tris)
    roll = np.argmin(tris, axis=1)
    out = np.array([np.roll(t, -r) for t, r in zip(tris, roll)])
    return out[np.lexsort(out.T[::-1])]


def compare(name, ref_pd, ours_pd, tol, flip=False, same_order=False):
    ref = points(ref_pd)
    if flip:
        ref = ref * np.array([-1.0, -1.0, 1.0])
    got = points(ours_pd)
    idx, dist = nearest(ref, got)
    if same_order and len(got) == len(ref):
        # Points that rounding made coincide would match either copy: keep the file's order.
        idx, dist = np.arange(len(got)), np.linalg.norm(got - ref, axis=1)
    back_idx, back_dist = nearest(got, ref)
    check(dist.max() <= tol and back_dist.max() <= tol,
          f"{name}: point sets agree (max distance {max(dist.max(), back_dist.max()):.3g} mm, tolerance {tol:g})")
    ref_tris, got_tris = triangles(ref_pd), triangles(ours_pd)
    check(len(got_tris) == len(ref_tris), f"{name}: {len(got_tris)} triangles, expected {len(ref_tris)}")
    if len(got_tris) == len(ref_tris):
        check(np.array_equal(canonical(idx[got_tris]), canonical(ref_tris)),
              f"{name}: the same oriented triangles")


def convert(binary, src, dst, *flags):
    r = subprocess.run([binary, src, dst, *flags], capture_output=True, text=True)
    check(r.returncode == 0, f"endoproto-convert {os.path.basename(src)} {os.path.basename(dst)} {' '.join(flags)}"
          + (f": {r.stderr.strip()}" if r.returncode else ""))
    return r.returncode == 0


def field_string(pd, name):
    a = pd.GetFieldData().GetAbstractArray(name)
    return a.GetValue(0) if a is not None and a.GetNumberOfValues() > 0 else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()

    source = os.path.join(args.data, "vmtk-aorta", "aorta-surface.vtp")
    if not os.path.exists(source):
        if os.environ.get("CI"):
            print(f"FAIL real data missing under CI: {source}")
            return 1
        print(f"skipped: no {source}")
        return 0
    tool = os.path.join(args.bin, "endoproto-convert")
    if not os.access(tool, os.X_OK):
        print(f"FAIL {tool} is missing: build the endoproto-convert target first")
        return 1
    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)
    work = lambda name: os.path.join(args.work, name)

    original = read(source)
    check(original.GetNumberOfPoints() == 6468 and original.GetNumberOfPolys() == 12932,
          "VTK reads the original: 6468 points, 12932 triangles")

    # 1. Our writers, read by VTK.
    for ext, tol in ((".vtp", 1e-6), (".stl", 1e-4), (".ply", 1e-6), (".obj", 1e-6), (".vtk", 1e-6)):
        out = work("ras" + ext)
        if convert(tool, source, out, "--input-frame", "ras", "--frame", "ras"):
            compare("ours" + ext + " (RAS)", original, read(out), tol)
    ours = read(work("ras.vtp"))
    check(field_string(ours, "SPACE") == "RAS", "ours.vtp carries FieldData SPACE = RAS")
    normals = ours.GetPointData().GetNormals()
    ref_normals = vtk_to_numpy(original.GetPointData().GetArray("Normals_"))
    check(normals is not None and np.abs(vtk_to_numpy(normals) - ref_normals).max() < 1e-7,
          "ours.vtp keeps the normals as the designated Normals array")
    for ext, tol in ((".vtp", 1e-6), (".stl", 1e-4)):
        out = work("lps" + ext)
        if convert(tool, source, out, "--input-frame", "ras"):
            compare("ours" + ext + " (LPS) vs original with x, y negated", original, read(out), tol, flip=True)
    check(field_string(read(work("lps.vtp")), "SPACE") == "LPS", "ours.vtp in LPS carries FieldData SPACE = LPS")

    # 2. VTK's writers, read by us.
    variants = []
    for name, mode, zlib, encode, big, uint64 in (
            ("ascii", "Ascii", False, True, False, False),
            ("base64", "Binary", False, True, False, False),
            ("base64-zlib", "Binary", True, True, False, False),
            ("base64-zlib-be-u64", "Binary", True, True, True, True),
            ("appended-raw", "Appended", False, False, False, True),
            ("appended-raw-zlib-be", "Appended", True, False, True, False),
            ("appended-base64-zlib-u64", "Appended", True, True, False, True)):
        w = vtk.vtkXMLPolyDataWriter()
        w.SetInputData(original)
        w.SetFileName(work("vtk-" + name + ".vtp"))
        getattr(w, "SetDataModeTo" + mode)()
        if not zlib:
            w.SetCompressorTypeToNone()
        w.SetEncodeAppendedData(encode)
        if big:
            w.SetByteOrderToBigEndian()
        if uint64:
            w.SetHeaderTypeToUInt64()
        else:
            w.SetHeaderTypeToUInt32()
        w.Write()
        variants.append((work("vtk-" + name + ".vtp"), 1e-6))
    triangulated = vtk.vtkTriangleFilter()
    triangulated.SetInputData(original)
    triangulated.Update()
    for ext, writer_class, binary in ((".stl", vtk.vtkSTLWriter, True), ("-ascii.stl", vtk.vtkSTLWriter, False),
                                      (".ply", vtk.vtkPLYWriter, True), ("-ascii.ply", vtk.vtkPLYWriter, False),
                                      (".obj", vtk.vtkOBJWriter, None)):
        w = writer_class()
        w.SetInputData(triangulated.GetOutput())
        w.SetFileName(work("vtk" + ext))
        if binary is not None:
            w.SetFileTypeToBinary() if binary else w.SetFileTypeToASCII()
        w.Write()
        variants.append((work("vtk" + ext), 1e-4))
    # Legacy VTK: its 4.2 and 5.1 file versions, ascii and binary; and as triangle strips.
    stripper = vtk.vtkStripper()
    stripper.SetInputData(triangulated.GetOutput())
    stripper.Update()
    for name, data, version, binary in (("42-ascii", original, 42, False), ("42-binary", original, 42, True),
                                        ("51-ascii", original, 51, False), ("51-binary", original, 51, True),
                                        ("strips-51-binary", stripper.GetOutput(), 51, True)):
        w = vtk.vtkPolyDataWriter()
        w.SetInputData(data)
        w.SetFileName(work("vtk-legacy-" + name + ".vtk"))
        w.SetFileVersion(version)
        w.SetFileTypeToBinary() if binary else w.SetFileTypeToASCII()
        w.Write()
        # VTK reads ascii points into float32: 1.5e-5 mm apart at 150 mm.
        variants.append((work("vtk-legacy-" + name + ".vtk"), 1e-4 if not binary else 1e-6))
    for path, tol in variants:
        out = os.path.splitext(path)[0] + "-ours.vtp"
        # VTK's ascii legacy writer rounds to 6 digits: there the truth is VTK's reading of it.
        ref = read(path) if "legacy" in path and "ascii" in path else original
        if convert(tool, path, out, "--input-frame", "ras", "--frame", "ras"):
            compare(os.path.basename(path) + " read by us", ref, read(out), tol, same_order=ref is not original)

    print(f"{len(FAILURES)} failure(s)")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
