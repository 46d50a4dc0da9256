#!/usr/bin/python3
"""Peer check of endoproto's volume writers: third-party readers (VTK 9, nibabel) and plain
numpy parsers read what endoproto-convert writes, and must find the voxels and the geometry the
source file holds.

1. The real VMTK angiogram aorta.mha (LPS, direction diag(-1,-1,1)) is converted to .nrrd,
   .nii.gz and .mha. VTK's MetaImage reader (which drops the direction matrix) reads the
   original and our copy; our NRRD is parsed with numpy + gzip, and read by VTK's NRRD reader
   when it accepts the file (it too drops directions: dims, spacing, origin, values are
   compared); nibabel reads our NIfTI, whose affine must map voxel (i,j,k) to the RAS
   point given by the data README, within 1e-3 mm.
2. nibabel writes a small volume with a non-symmetric rotated affine (once with sform, once with
   qform only); endoproto-convert turns it into .mha, .nrrd and .nii; the MetaImage
   TransformMatrix (ITK order: one direction column per axis), the NRRD space directions and
   nibabel's affine of our .nii must all describe nibabel's grid, within 1e-4 mm.

Usage: test_volume_peers.py --bin BUILD/bin --data SHARED_DATA --work SCRATCH
Exits non-zero with a message on the first mismatch; prints one summary line on success.
"""
import argparse
import gzip
import os
import shutil
import subprocess
import sys
import zlib

import nibabel as nib
import numpy as np
# The serial readers, imported alone: "import vtk" also loads the MPI module, whose factory
# replaces vtkNrrdReader by vtkPNrrdReader, which fails without an MPI controller.
from vtkmodules.vtkIOImage import vtkMetaImageReader, vtkNrrdReader
from vtkmodules.util.numpy_support import vtk_to_numpy

RAS_FROM_LPS = np.diag([-1.0, -1.0, 1.0])


class Mismatch(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Mismatch(message)


def convert(exe, src, dst):
    result = subprocess.run([exe, str(src), str(dst)], capture_output=True, text=True)
    check(result.returncode == 0,
          f"endoproto-convert {src} {dst} failed ({result.returncode}): {result.stderr.strip()}")


def vtk_image(reader_class, path):
    reader = reader_class()
    reader.SetFileName(str(path))
    reader.Update()
    image = reader.GetOutput()
    scalars = image.GetPointData().GetScalars()
    if scalars is None:
        return None
    return {
        "dims": tuple(image.GetDimensions()),
        "spacing": np.array(image.GetSpacing()),
        "origin": np.array(image.GetOrigin()),
        "values": vtk_to_numpy(scalars).copy(),  # x fastest, like our voxel order
    }


def split_attached(path, separator):
    data = open(path, "rb").read()
    at = data.index(separator)
    return data[:at].decode("ascii"), data[at + len(separator):]


def parse_metaimage(path):
    """Header fields and decoded voxels of an .mha with LOCAL data, independently of endoproto."""
    data = open(path, "rb").read()
    fields, pos = {}, 0
    while True:
        end = data.index(b"\n", pos)
        key, value = data[pos:end].decode("ascii").split("=", 1)
        fields[key.strip()] = value.strip()
        pos = end + 1
        if key.strip() == "ElementDataFile":
            break
    check(fields["ElementDataFile"] == "LOCAL", f"{path}: ElementDataFile is not LOCAL")
    payload = data[pos:]
    if fields.get("CompressedData") == "True":
        payload = zlib.decompress(payload[: int(fields["CompressedDataSize"])])
    dtype = {"MET_UCHAR": "u1", "MET_SHORT": "<i2", "MET_USHORT": "<u2", "MET_FLOAT": "<f4"}[fields["ElementType"]]
    matrix = np.array(fields["TransformMatrix"].split(), float)
    # ITK MetaImageIO: TransformMatrix[3a + r] = direction(r, a), one direction column per axis.
    direction = matrix.reshape(3, 3).T
    return {
        "fields": fields,
        "dims": tuple(int(x) for x in fields["DimSize"].split()),
        "spacing": np.array(fields["ElementSpacing"].split(), float),
        "origin": np.array(fields["Offset"].split(), float),
        "direction": direction,
        "values": np.frombuffer(payload, dtype),
    }


def parse_nrrd(path):
    """Header fields and decoded voxels of an attached NRRD, independently of endoproto."""
    header, payload = split_attached(path, b"\n\n")
    lines = header.split("\n")
    check(lines[0].startswith("NRRD000"), f"{path}: bad magic {lines[0]!r}")
    fields = {}
    for line in lines[1:]:
        if line.startswith("#") or ":=" in line:
            continue
        key, value = line.split(": ", 1)
        fields[key] = value
    if fields["encoding"] in ("gzip", "gz"):
        payload = gzip.decompress(payload)
    else:
        check(fields["encoding"] == "raw", f"{path}: unexpected encoding {fields['encoding']}")
    dtype = {"uint8": "u1", "int16": "i2", "uint16": "u2", "float": "f4"}[fields["type"]]
    dtype = ("<" if fields.get("endian", "little") == "little" else ">") + dtype

    def vector(text):
        return np.array(text.strip().strip("()").split(","), float)

    vectors = [vector(v + ")") for v in fields["space directions"].split(")") if v.strip()]
    return {
        "fields": fields,
        "dims": tuple(int(x) for x in fields["sizes"].split()),
        "space": fields["space"],
        "axes": np.column_stack(vectors),  # column a: LPS step of index axis a (mm)
        "origin": vector(fields["space origin"]),
        "values": np.frombuffer(payload, dtype),
    }


def check_real_aorta(exe, data_dir, work):
    src = os.path.join(data_dir, "vmtk-aorta", "aorta.mha")
    out_nrrd = os.path.join(work, "aorta.nrrd")
    out_nii = os.path.join(work, "aorta.nii.gz")
    out_mha = os.path.join(work, "aorta_copy.mha")
    for out in (out_nrrd, out_nii, out_mha):
        convert(exe, src, out)

    ref = vtk_image(vtkMetaImageReader, src)
    check(ref is not None and ref["dims"] == (157, 393, 34), f"VTK read {src} as {ref and ref['dims']}")
    nx, ny, nz = ref["dims"]
    values = ref["values"]

    # Our MetaImage copy, through VTK (dims, spacing, origin, values) and through the header.
    ours = vtk_image(vtkMetaImageReader, out_mha)
    check(ours is not None, f"VTK could not read {out_mha}")
    check(ours["dims"] == ref["dims"], f"{out_mha}: VTK dims {ours['dims']} != {ref['dims']}")
    check(np.allclose(ours["spacing"], ref["spacing"], atol=1e-9, rtol=0), f"{out_mha}: spacing {ours['spacing']}")
    check(np.allclose(ours["origin"], ref["origin"], atol=1e-9, rtol=0), f"{out_mha}: origin {ours['origin']}")
    check(ours["values"].dtype == values.dtype and np.array_equal(ours["values"], values),
          f"{out_mha}: VTK values differ from the original")
    mha = parse_metaimage(out_mha)
    check(np.array_equal(mha["direction"], np.diag([-1.0, -1.0, 1.0])),
          f"{out_mha}: TransformMatrix {mha['fields']['TransformMatrix']} (expected -1 0 0 0 -1 0 0 0 1)")
    check(mha["fields"]["AnatomicalOrientation"] == "LPI",
          f"{out_mha}: AnatomicalOrientation {mha['fields']['AnatomicalOrientation']} (the original says LPI)")
    check(np.array_equal(mha["values"], values), f"{out_mha}: decoded values differ")

    # Our NRRD: parsed independently; VTK's reader too when it accepts the encoding.
    nrrd = parse_nrrd(out_nrrd)
    check(nrrd["dims"] == ref["dims"], f"{out_nrrd}: sizes {nrrd['dims']}")
    check(nrrd["space"] in ("left-posterior-superior", "LPS"), f"{out_nrrd}: space {nrrd['space']}")
    expected_axes = np.diag([-0.878906, -0.878906, 1.50009])
    check(np.allclose(nrrd["axes"], expected_axes, atol=1e-9, rtol=0), f"{out_nrrd}: space directions {nrrd['axes']}")
    check(np.allclose(nrrd["origin"], [-156.445, -24.6094, 0.0], atol=1e-9, rtol=0),
          f"{out_nrrd}: space origin {nrrd['origin']}")
    check(np.array_equal(nrrd["values"].astype("<f4"), values), f"{out_nrrd}: decoded values differ")
    vtk_nrrd = vtk_image(vtkNrrdReader, out_nrrd)
    vtk_nrrd_note = "vtkNrrdReader refused the gzip file"
    if vtk_nrrd is not None:
        check(vtk_nrrd["dims"] == ref["dims"], f"{out_nrrd}: vtkNrrdReader dims {vtk_nrrd['dims']}")
        check(np.allclose(vtk_nrrd["spacing"], ref["spacing"], atol=1e-6, rtol=0),
              f"{out_nrrd}: vtkNrrdReader spacing {vtk_nrrd['spacing']}")
        check(np.allclose(vtk_nrrd["origin"], ref["origin"], atol=1e-6, rtol=0),
              f"{out_nrrd}: vtkNrrdReader origin {vtk_nrrd['origin']}")
        check(np.array_equal(vtk_nrrd["values"], values), f"{out_nrrd}: vtkNrrdReader values differ")
        vtk_nrrd_note = "vtkNrrdReader agrees"

    # Our NIfTI through nibabel: data axes are (i, j, k); the affine maps to the README's RAS.
    img = nib.load(out_nii)
    data = np.asarray(img.dataobj)
    check(data.shape == (nx, ny, nz), f"{out_nii}: nibabel shape {data.shape}")
    volume_ijk = values.reshape(nz, ny, nx).transpose(2, 1, 0)
    check(np.array_equal(img.get_fdata(), volume_ijk.astype(np.float64)), f"{out_nii}: nibabel data differ")
    for i, j, k in [(0, 0, 0), (156, 0, 0), (0, 392, 0), (0, 0, 33), (78, 196, 17), (156, 392, 33)]:
        lps = np.array([-156.445 - 0.878906 * i, -24.6094 - 0.878906 * j, 1.50009 * k])
        ras = RAS_FROM_LPS @ lps
        got = img.affine @ np.array([i, j, k, 1.0])
        check(np.allclose(got[:3], ras, atol=1e-3, rtol=0), f"{out_nii}: voxel {(i, j, k)} at RAS {got[:3]}, expected {ras}")
    check(np.allclose(img.get_qform(), img.get_sform(), atol=1e-4), f"{out_nii}: qform and sform disagree")
    return vtk_nrrd_note


def check_rotated_grid(exe, work):
    """A non-symmetric rotation, so a transposed matrix or a missed frame flip cannot agree."""
    axis = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
    angle = 0.4
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rotation = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)
    spacing = np.array([0.5, 0.8, 1.7])
    affine = np.eye(4)
    affine[:3, :3] = rotation @ np.diag(spacing)
    affine[:3, 3] = [12.3, -45.6, 78.9]
    rng = np.random.default_rng(7)
    data = rng.integers(-32768, 32767, size=(7, 5, 3), dtype=np.int16)

    for route in ("sform", "qform"):
        src = os.path.join(work, f"rot_{route}.nii.gz")
        img = nib.Nifti1Image(data, affine)
        img.header.set_xyzt_units("mm")
        if route == "qform":
            img.set_sform(None, code=0)
            img.set_qform(affine, code=1)
        nib.save(img, src)

        out_mha = os.path.join(work, f"rot_{route}.mha")
        out_nrrd = os.path.join(work, f"rot_{route}.nrrd")
        out_nii = os.path.join(work, f"rot_{route}_out.nii")
        for out in (out_mha, out_nrrd, out_nii):
            convert(exe, src, out)
        lps_linear = RAS_FROM_LPS @ affine[:3, :3]
        lps_origin = RAS_FROM_LPS @ affine[:3, 3]
        values = data.transpose(2, 1, 0).ravel()  # i fastest

        back = nib.load(out_nii)
        check(np.allclose(back.affine, affine, atol=1e-4), f"{out_nii} ({route}): nibabel affine\n{back.affine}\n!=\n{affine}")
        check(np.array_equal(np.asarray(back.dataobj), data), f"{out_nii} ({route}): nibabel data differ")

        mha = parse_metaimage(out_mha)
        check(mha["dims"] == (7, 5, 3), f"{out_mha}: DimSize {mha['dims']}")
        check(np.allclose(mha["direction"] @ np.diag(mha["spacing"]), lps_linear, atol=1e-4),
              f"{out_mha} ({route}): TransformMatrix/ElementSpacing do not describe nibabel's axes:\n"
              f"{mha['direction']}\nexpected columns\n{lps_linear}")
        check(np.allclose(mha["origin"], lps_origin, atol=1e-4), f"{out_mha} ({route}): Offset {mha['origin']}")
        check(np.array_equal(mha["values"], values), f"{out_mha} ({route}): values differ")

        nrrd = parse_nrrd(out_nrrd)
        check(np.allclose(nrrd["axes"], lps_linear, atol=1e-4),
              f"{out_nrrd} ({route}): space directions\n{nrrd['axes']}\nexpected\n{lps_linear}")
        check(np.allclose(nrrd["origin"], lps_origin, atol=1e-4), f"{out_nrrd} ({route}): space origin {nrrd['origin']}")
        check(np.array_equal(nrrd["values"], values), f"{out_nrrd} ({route}): values differ")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--bin", required=True, help="folder holding endoproto-convert")
    parser.add_argument("--data", required=True, help="shared data folder holding vmtk-aorta/")
    parser.add_argument("--work", required=True, help="scratch folder (emptied first)")
    args = parser.parse_args()

    exe = os.path.join(args.bin, "endoproto-convert")
    if not os.access(exe, os.X_OK):
        print(f"test_volume_peers: {exe} is not built", file=sys.stderr)
        return 1
    if not os.path.exists(os.path.join(args.data, "vmtk-aorta", "aorta.mha")):
        if os.environ.get("CI"):
            print(f"test_volume_peers: real data missing under {args.data}", file=sys.stderr)
            return 1
        print(f"test_volume_peers: SKIPPED, real data missing under {args.data}")
        return 0
    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)
    try:
        note = check_real_aorta(exe, args.data, args.work)
        check_rotated_grid(exe, args.work)
    except Mismatch as e:
        print(f"test_volume_peers: MISMATCH: {e}", file=sys.stderr)
        return 1
    print("test_volume_peers: aorta.mha -> .mha/.nrrd/.nii.gz read back by VTK, numpy and nibabel "
          f"({note}); rotated grid agrees through sform and qform routes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
