#!/usr/bin/python3
"""Adds to the fuzz seed corpus the files that independent writers produce: VTK 9.1 (.vtp in
appended raw/base64 and big-endian forms with triangle strips and vertex cells, STL, PLY, OBJ,
PNG/TIFF, MetaImage) and nibabel (NIfTI-1 and NIfTI-2). Their layouts differ from what our own
writers emit, which is what a reader meets in practice.

    /usr/bin/python3 tests/fuzz/make_corpus.py OUT_FOLDER     writes OUT_FOLDER/<harness>/<seed>
Debian's interpreter: it has python3-vtk9, python3-nibabel and numpy.
"""
import os
import sys

import nibabel as nib
import numpy as np
import vtk
from vtk.util import numpy_support


def path(out, harness, name):
    os.makedirs(os.path.join(out, harness), exist_ok=True)
    return os.path.join(out, harness, name)


def polydata():
    """A quad strip, a triangle, a polyline and a vertex, with point, cell and field data."""
    pts = vtk.vtkPoints()
    for p in [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 2, 0), (1, 2, 1)]:
        pts.InsertNextPoint(p)
    pd = vtk.vtkPolyData()
    pd.SetPoints(pts)
    verts = vtk.vtkCellArray()
    verts.InsertNextCell(1, [5])
    lines = vtk.vtkCellArray()
    lines.InsertNextCell(3, [0, 2, 4])
    polys = vtk.vtkCellArray()
    polys.InsertNextCell(3, [1, 3, 5])
    strips = vtk.vtkCellArray()
    strips.InsertNextCell(6, [0, 1, 2, 3, 4, 5])
    pd.SetVerts(verts)
    pd.SetLines(lines)
    pd.SetPolys(polys)
    pd.SetStrips(strips)
    radius = numpy_support.numpy_to_vtk(np.linspace(1.0, 2.0, 6).astype(np.float32), deep=1)
    radius.SetName("MaximumInscribedSphereRadius")
    pd.GetPointData().AddArray(radius)
    normals = numpy_support.numpy_to_vtk(np.tile([0.0, 0.0, 1.0], (6, 1)), deep=1)
    normals.SetName("Normals")
    pd.GetPointData().SetNormals(normals)
    ids = numpy_support.numpy_to_vtk(np.arange(4, dtype=np.int16), deep=1)
    ids.SetName("CellId")
    pd.GetCellData().AddArray(ids)
    space = vtk.vtkStringArray()
    space.SetName("SPACE")
    space.InsertNextValue("RAS")
    pd.GetFieldData().AddArray(space)
    return pd


def write_vtp(pd, filename, mode, compress, big_endian=False, uint64=True):
    w = vtk.vtkXMLPolyDataWriter()
    w.SetFileName(filename)
    w.SetInputData(pd)
    {"ascii": w.SetDataModeToAscii, "binary": w.SetDataModeToBinary,
     "appended": w.SetDataModeToAppended}[mode]()
    if mode == "appended":
        w.SetEncodeAppendedData(compress == "base64")
    if compress == "zlib":
        w.SetCompressorTypeToZLib()
    else:
        w.SetCompressorTypeToNone()
    if big_endian:
        w.SetByteOrderToBigEndian()
    if uint64:
        w.SetHeaderTypeToUInt64()
    else:
        w.SetHeaderTypeToUInt32()
    assert w.Write() == 1, filename


def triangle_surface():
    """A closed octahedron, cleaned so every writer sees triangles only."""
    src = vtk.vtkPlatonicSolidSource()
    src.SetSolidTypeToOctahedron()
    tri = vtk.vtkTriangleFilter()
    tri.SetInputConnection(src.GetOutputPort())
    norms = vtk.vtkPolyDataNormals()
    norms.SetInputConnection(tri.GetOutputPort())
    norms.Update()
    return norms.GetOutput()


def vtk_image(dtype, dims=(4, 3, 1)):
    img = vtk.vtkImageData()
    img.SetDimensions(*dims)
    img.SetSpacing(0.5, 0.75, 1.5)
    img.SetOrigin(-3.0, 2.0, 1.0)
    values = (np.arange(np.prod(dims)) * 7 % 251).astype(dtype)
    arr = numpy_support.numpy_to_vtk(values, deep=1)
    img.GetPointData().SetScalars(arr)
    return img


def main(out):
    pd = polydata()
    for harness in ("vtp", "vtp_centreline"):
        write_vtp(pd, path(out, harness, "vtk-appended-raw.vtp"), "appended", "none")
    write_vtp(pd, path(out, "vtp", "vtk-appended-base64-zlib-uint32.vtp"), "appended", "base64", uint64=False)
    write_vtp(pd, path(out, "vtp", "vtk-binary-zlib-big-endian.vtp"), "binary", "zlib", big_endian=True)
    write_vtp(pd, path(out, "vtp", "vtk-ascii.vtp"), "ascii", "none")
    write_vtp(pd, path(out, "vtp", "vtk-appended-raw-zlib.vtp"), "appended", "zlib")

    surface = triangle_surface()
    write_vtp(surface, path(out, "vtp_mesh", "vtk-octahedron-appended.vtp"), "appended", "none")
    for binary in (True, False):
        w = vtk.vtkSTLWriter()
        w.SetFileName(path(out, "stl", "vtk-octahedron-%s.stl" % ("binary" if binary else "ascii")))
        w.SetInputData(surface)
        w.SetFileTypeToBinary() if binary else w.SetFileTypeToASCII()
        assert w.Write() == 1
    for name, setup in (("ascii", lambda w: w.SetFileTypeToASCII()),
                        ("binary-le", lambda w: (w.SetFileTypeToBinary(), w.SetDataByteOrderToLittleEndian())),
                        ("binary-be", lambda w: (w.SetFileTypeToBinary(), w.SetDataByteOrderToBigEndian()))):
        w = vtk.vtkPLYWriter()
        w.SetFileName(path(out, "ply", "vtk-octahedron-%s.ply" % name))
        w.SetInputData(surface)
        setup(w)
        assert w.Write() == 1
    w = vtk.vtkOBJWriter()
    w.SetFileName(path(out, "obj", "vtk-octahedron.obj"))
    w.SetInputData(surface)
    assert w.Write() == 1

    for ext, cls in (("png", vtk.vtkPNGWriter), ("tif", vtk.vtkTIFFWriter)):
        for dtype in (np.uint8, np.uint16):
            w = cls()
            w.SetFileName(path(out, "slices", "vtk-%s.%s" % (np.dtype(dtype).name, ext)))
            w.SetInputData(vtk_image(dtype))
            w.Write()
    for compress in (True, False):
        w = vtk.vtkMetaImageWriter()
        name = path(out, "metaimage", "vtk-%s.mha" % ("zlib" if compress else "raw"))
        w.SetFileName(name)
        w.SetInputData(vtk_image(np.int16, (3, 2, 2)))
        w.SetCompression(compress)
        w.Write()

    data = (np.arange(24).reshape(4, 3, 2) * 3 - 20).astype(np.int16)
    affine = np.array([[0.0, -0.5, 0.0, 10.0], [0.8, 0.0, 0.0, -5.0], [0.0, 0.0, 1.25, 2.0], [0, 0, 0, 1]])
    img1 = nib.Nifti1Image(data, affine)
    img1.set_qform(affine, code=1)
    img1.set_sform(affine, code=2)
    nib.save(img1, path(out, "nifti", "nibabel-nifti1-qform-sform.nii"))
    img1s = nib.Nifti1Image(data.astype(np.float64), affine)
    img1s.header.set_slope_inter(2.0, -1.0)
    nib.save(img1s, path(out, "nifti", "nibabel-nifti1-scaled.nii.gz"))
    img2 = nib.Nifti2Image(data.astype(np.uint16), affine)
    nib.save(img2, path(out, "nifti", "nibabel-nifti2.nii"))
    big = nib.Nifti1Image(data.astype(">i4"), affine)
    big.header.set_data_dtype(">i4")
    nib.save(big, path(out, "nifti", "nibabel-nifti1-big-endian-int32.nii"))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: make_corpus.py OUT_FOLDER")
    main(sys.argv[1])
