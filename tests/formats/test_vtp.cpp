// VTK XML PolyData reader and writer (formats/vtk/polydata.hpp).
// Truths: the real VMTK files (counts and value ranges from the data README and from the
// RangeMin/RangeMax attributes VTK wrote into them), small files written by VTK 9.1 itself in
// each of its encodings (inline below, all holding the same tetrahedron), and exact round trips.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/vtk/base64.hpp"
#include "formats/vtk/polydata.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using namespace endoproto::vtk;

namespace {

fs::path aorta_dir() { return fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta"; }

bool have_data() {
  if (fs::exists(aorta_dir() / "aorta-surface.vtp")) return true;
  if (std::getenv("CI")) ADD_FAILURE() << "real data missing under CI: " << aorta_dir();
  return false;
}

const endoproto::testing::ScratchFolder kScratch("vtp");

fs::path scratch(const std::string& name) { return kScratch.root() / name; }

fs::path write_text(const std::string& name, const std::string& content) {
  const fs::path p = scratch(name);
  write_file_atomic(p, content);
  return p;
}

// Expects read_vtp(path) to throw a FormatError whose message names the file and `field`.
void expect_error(const fs::path& path, const std::string& field, const std::string& detail = "",
                  const ReadLimits& limits = default_limits()) {
  try {
    read_vtp(path, limits);
    ADD_FAILURE() << "no error reading " << path;
  } catch (const FormatError& e) {
    const std::string m = e.what();
    if (std::getenv("ENDOPROTO_SHOW_ERRORS")) std::cout << m << "\n";
    EXPECT_NE(m.find(path.string()), std::string::npos) << m;
    EXPECT_NE(m.find(field), std::string::npos) << "field \"" << field << "\" not in: " << m;
    if (!detail.empty()) {
      EXPECT_NE(m.find(detail), std::string::npos) << "\"" << detail << "\" not in: " << m;
    }
  }
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Files written by VTK 9.1 (vtkXMLPolyDataWriter) from one tetrahedron: points (0,0,0) (1,0,0)
// (0,1,0) (0,0,1), triangles (0 2 1) (0 1 3) (0 3 2) (1 2 3), point array w = 0 0.5 1 1.5 (Float64),
// cell array FaceLabel = 0 1 0 1 (Int32), field string array SPACE = "RAS". Only markup outside
// the data was compacted (padding, empty sections, range attributes); appended offsets count
// from the '_' and are unchanged.
constexpr char kAscii[] = R"VTP(<?xml version="1.0"?>
<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian" header_type="UInt32">
<PolyData>
<FieldData>
<Array type="String" Name="SPACE" NumberOfTuples="1" format="ascii">
82 65 83 0
</Array>
</FieldData>
<Piece NumberOfPoints="4" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="4">
<PointData>
<DataArray type="Float64" Name="w" format="ascii" RangeMin="0" RangeMax="1.5">
0 0.5 1 1.5
</DataArray>
</PointData>
<CellData>
<DataArray type="Int32" Name="FaceLabel" format="ascii" RangeMin="0" RangeMax="1">
0 1 0 1
</DataArray>
</CellData>
<Points>
<DataArray type="Float64" Name="Points" NumberOfComponents="3" format="ascii" RangeMin="0" RangeMax="1">
0 0 0 1 0 0
0 1 0 0 0 1
</DataArray>
</Points>
<Verts>
<DataArray type="Int64" Name="connectivity" format="ascii" RangeMin="1e+299" RangeMax="-1e+299">
</DataArray>
<DataArray type="Int64" Name="offsets" format="ascii" RangeMin="1e+299" RangeMax="-1e+299">
</DataArray>
</Verts>
<Lines>
<DataArray type="Int64" Name="connectivity" format="ascii" RangeMin="1e+299" RangeMax="-1e+299">
</DataArray>
<DataArray type="Int64" Name="offsets" format="ascii" RangeMin="1e+299" RangeMax="-1e+299">
</DataArray>
</Lines>
<Strips>
<DataArray type="Int64" Name="connectivity" format="ascii" RangeMin="1e+299" RangeMax="-1e+299">
</DataArray>
<DataArray type="Int64" Name="offsets" format="ascii" RangeMin="1e+299" RangeMax="-1e+299">
</DataArray>
</Strips>
<Polys>
<DataArray type="Int64" Name="connectivity" format="ascii" RangeMin="0" RangeMax="3">
0 2 1 0 1 3
0 3 2 1 2 3
</DataArray>
<DataArray type="Int64" Name="offsets" format="ascii" RangeMin="3" RangeMax="12">
3 6 9 12
</DataArray>
</Polys>
</Piece>
</PolyData>
</VTKFile>
)VTP";

constexpr char kBinaryZlib[] = R"VTP(<?xml version="1.0"?>
<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian" header_type="UInt32" compressor="vtkZLibDataCompressor">
<PolyData>
<FieldData>
<Array type="String" Name="SPACE" NumberOfTuples="1" format="binary">
AQAAAACAAAAEAAAADAAAAA==eJwLcgxmAAACtQDn
</Array>
</FieldData>
<Piece NumberOfPoints="4" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="4">
<PointData>
<DataArray type="Float64" Name="w" format="binary">
AQAAAACAAAAgAAAAFAAAAA==eJxjYEAGD+wh9Aco/cMeACHVA4Y=
</DataArray>
</PointData>
<CellData>
<DataArray type="Int32" Name="FaceLabel" format="binary">
AQAAAACAAAAQAAAAEQAAAA==eJxjYGBgYGSAABANAAAgAAM=
</DataArray>
</CellData>
<Points>
<DataArray type="Float64" Name="Points" NumberOfComponents="3" format="binary">
AQAAAACAAABgAAAAEgAAAA==eJxjYMAHPtjjlSZCHgB4XQOO
</DataArray>
</Points>
<Polys>
<DataArray type="Int64" Name="connectivity" format="binary">
AQAAAACAAABgAAAAHQAAAA==eJxjYIAAJijNyIAKYHxmNHEYH10fE5o8AANQABM=
</DataArray>
<DataArray type="Int64" Name="offsets" format="binary">
AQAAAACAAAAgAAAAEwAAAA==eJxjZoAANijNCaV5oDQAAgAAHw==
</DataArray>
</Polys>
</Piece>
</PolyData>
</VTKFile>
)VTP";

constexpr char kBinary[] = R"VTP(<?xml version="1.0"?>
<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian" header_type="UInt32">
<PolyData>
<FieldData>
<Array type="String" Name="SPACE" NumberOfTuples="1" format="binary">
BAAAAFJBUwA=
</Array>
</FieldData>
<Piece NumberOfPoints="4" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="4">
<PointData>
<DataArray type="Float64" Name="w" format="binary" RangeMin="0" RangeMax="1.5">
IAAAAAAAAAAAAAAAAAAAAAAA4D8AAAAAAADwPwAAAAAAAPg/
</DataArray>
</PointData>
<CellData>
<DataArray type="Int32" Name="FaceLabel" format="binary" RangeMin="0" RangeMax="1">
EAAAAAAAAAABAAAAAAAAAAEAAAA=
</DataArray>
</CellData>
<Points>
<DataArray type="Float64" Name="Points" NumberOfComponents="3" format="binary" RangeMin="0" RangeMax="1">
YAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAPA/AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA8D8AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAADwPw==
<InformationKey name="L2_NORM_RANGE" location="vtkDataArray" length="2">
<Value index="0">
0
</Value>
<Value index="1">
1
</Value>
</InformationKey>
</DataArray>
</Points>
<Verts>
<DataArray type="Int64" Name="connectivity" format="binary" RangeMin="1e+299" RangeMax="-1e+299">
AAAAAA==
</DataArray>
<DataArray type="Int64" Name="offsets" format="binary" RangeMin="1e+299" RangeMax="-1e+299">
AAAAAA==
</DataArray>
</Verts>
<Lines>
<DataArray type="Int64" Name="connectivity" format="binary" RangeMin="1e+299" RangeMax="-1e+299">
AAAAAA==
</DataArray>
<DataArray type="Int64" Name="offsets" format="binary" RangeMin="1e+299" RangeMax="-1e+299">
AAAAAA==
</DataArray>
</Lines>
<Strips>
<DataArray type="Int64" Name="connectivity" format="binary" RangeMin="1e+299" RangeMax="-1e+299">
AAAAAA==
</DataArray>
<DataArray type="Int64" Name="offsets" format="binary" RangeMin="1e+299" RangeMax="-1e+299">
AAAAAA==
</DataArray>
</Strips>
<Polys>
<DataArray type="Int64" Name="connectivity" format="binary" RangeMin="0" RangeMax="3">
YAAAAAAAAAAAAAAAAgAAAAAAAAABAAAAAAAAAAAAAAAAAAAAAQAAAAAAAAADAAAAAAAAAAAAAAAAAAAAAwAAAAAAAAACAAAAAAAAAAEAAAAAAAAAAgAAAAAAAAADAAAAAAAAAA==
</DataArray>
<DataArray type="Int64" Name="offsets" format="binary" RangeMin="3" RangeMax="12">
IAAAAAMAAAAAAAAABgAAAAAAAAAJAAAAAAAAAAwAAAAAAAAA
</DataArray>
</Polys>
</Piece>
</PolyData>
</VTKFile>
)VTP";

constexpr char kAppendedBase64Zlib[] = R"VTP(<?xml version="1.0"?>
<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64" compressor="vtkZLibDataCompressor">
<PolyData>
<FieldData>
<Array type="String" Name="SPACE" NumberOfTuples="1" format="appended" offset="0"/>
</FieldData>
<Piece NumberOfPoints="4" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="4">
<PointData>
<DataArray type="Float64" Name="w" format="appended" offset="60">
</DataArray>
</PointData>
<CellData>
<DataArray type="Int32" Name="FaceLabel" format="appended" offset="132">
</DataArray>
</CellData>
<Points>
<DataArray type="Float64" Name="Points" NumberOfComponents="3" format="appended" offset="200">
</DataArray>
</Points>
<Polys>
<DataArray type="Int64" Name="connectivity" format="appended" offset="460"/>
<DataArray type="Int64" Name="offsets" format="appended" offset="544"/>
</Polys>
</Piece>
</PolyData>
<AppendedData encoding="base64">
_AQAAAAAAAAAAgAAAAAAAAAQAAAAAAAAADAAAAAAAAAA=eJwLcgxmAAACtQDnAQAAAAAAAAAAgAAAAAAAACAAAAAAAAAAFAAAAAAAAAA=eJxjYEAGD+wh9Aco/cMeACHVA4Y=AQAAAAAAAAAAgAAAAAAAABAAAAAAAAAAEQAAAAAAAAA=eJxjYGBgYGSAABANAAAgAAM=AQAAAAAAAAAAgAAAAAAAAGAAAAAAAAAAEgAAAAAAAAA=eJxjYMAHPtjjlSZCHgB4XQOOAAAAAAAAAAAAgAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAgAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAgAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAgAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAgAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAgAAAAAAAAAAAAAAAAAAAAQAAAAAAAAAAgAAAAAAAAGAAAAAAAAAAHQAAAAAAAAA=eJxjYIAAJijNyIAKYHxmNHEYH10fE5o8AANQABM=AQAAAAAAAAAAgAAAAAAAACAAAAAAAAAAEwAAAAAAAAA=eJxjZoAANijNCaV5oDQAAgAAHw==
  </AppendedData>
</VTKFile>
)VTP";

constexpr char kAppendedRaw[] = R"VTP(<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian" header_type="UInt32">
<PolyData>
<FieldData>
<Array type="String" Name="SPACE" NumberOfTuples="1" format="appended" offset="0"/>
</FieldData>
<Piece NumberOfPoints="4" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="4">
<PointData>
<DataArray type="Float64" Name="w" format="appended" offset="8">
</DataArray>
</PointData>
<CellData>
<DataArray type="Int32" Name="FaceLabel" format="appended" offset="44">
</DataArray>
</CellData>
<Points>
<DataArray type="Float64" Name="Points" NumberOfComponents="3" format="appended" offset="64">
</DataArray>
</Points>
<Polys>
<DataArray type="Int64" Name="connectivity" format="appended" offset="188"/>
<DataArray type="Int64" Name="offsets" format="appended" offset="288"/>
</Polys>
</Piece>
</PolyData>
<AppendedData encoding="raw">
_)VTP"
    "\x04\x00\x00\x00\x52\x41\x53\x00\x20\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\xe0\x3f\x00\x00\x00\x00\x00\x00\xf0\x3f\x00\x00\x00\x00\x00\x00\xf8\x3f\x10\x00\x00\x00"
    "\x00\x00\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x60\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\xf0\x3f\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\xf0\x3f\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\xf0\x3f\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x60\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x02\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00\x03\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x03\x00\x00\x00\x00\x00\x00\x00\x02\x00\x00\x00\x00\x00\x00\x00"
    "\x01\x00\x00\x00\x00\x00\x00\x00\x02\x00\x00\x00\x00\x00\x00\x00\x03\x00\x00\x00\x00\x00\x00\x00"
    "\x20\x00\x00\x00\x03\x00\x00\x00\x00\x00\x00\x00\x06\x00\x00\x00\x00\x00\x00\x00\x09\x00\x00\x00"
    "\x00\x00\x00\x00\x0c\x00\x00\x00\x00\x00\x00\x00\x0a\x20\x20\x3c\x2f\x41\x70\x70\x65\x6e\x64\x65"
    "\x64\x44\x61\x74\x61\x3e\x0a\x3c\x2f\x56\x54\x4b\x46\x69\x6c\x65\x3e\x0a";

constexpr char kAppendedRawZlibBigendianUint64[] = R"VTP(<VTKFile type="PolyData" version="1.0" byte_order="BigEndian" header_type="UInt64" compressor="vtkZLibDataCompressor">
<PolyData>
<FieldData>
<Array type="String" Name="SPACE" NumberOfTuples="1" format="appended" offset="0"/>
</FieldData>
<Piece NumberOfPoints="4" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="4">
<PointData>
<DataArray type="Float64" Name="w" format="appended" offset="44">
</DataArray>
</PointData>
<CellData>
<DataArray type="Int32" Name="FaceLabel" format="appended" offset="96">
</DataArray>
</CellData>
<Points>
<DataArray type="Float64" Name="Points" NumberOfComponents="3" format="appended" offset="143">
</DataArray>
</Points>
<Polys>
<DataArray type="Int64" Name="connectivity" format="appended" offset="337"/>
<DataArray type="Int64" Name="offsets" format="appended" offset="397"/>
</Polys>
</Piece>
</PolyData>
<AppendedData encoding="raw">
_)VTP"
    "\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00\x04"
    "\x00\x00\x00\x00\x00\x00\x00\x0c\x78\x9c\x0b\x72\x0c\x66\x00\x00\x02\xb5\x00\xe7\x00\x00\x00\x00"
    "\x00\x00\x00\x01\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00\x20\x00\x00\x00\x00"
    "\x00\x00\x00\x14\x78\x9c\x63\x60\x80\x00\xfb\x07\x50\xfa\x03\x94\xfe\x01\xa1\x01\x34\xe8\x03\x86"
    "\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00\x10"
    "\x00\x00\x00\x00\x00\x00\x00\x0f\x78\x9c\x63\x60\x00\x03\x46\x06\x28\x0d\x00\x00\x1a\x00\x03\x00"
    "\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00\x60\x00"
    "\x00\x00\x00\x00\x00\x00\x12\x78\x9c\x63\x60\xc0\x0e\xec\x3f\xe0\x90\x20\x51\x1e\x00\x8b\x98\x03"
    "\x8e\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x60\x00\x00\x00\x00\x00\x00\x00\x1c\x78\x9c\x63\x60\x40\x01\x4c\x50\x9a\x11\x55\x18\xce\x67\x46"
    "\x13\x87\xf1\xd1\xf5\xc1\xf8\xcc\x00\x02\xd2\x00\x13\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00"
    "\x00\x00\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00\x20\x00\x00\x00\x00\x00\x00\x00\x15\x78\x9c\x63"
    "\x60\x00\x03\x66\x08\xc5\xc0\x06\xa5\x39\xa1\x34\x0f\x00\x01\x2e\x00\x1f\x0a\x20\x20\x3c\x2f\x41"
    "\x70\x70\x65\x6e\x64\x65\x64\x44\x61\x74\x61\x3e\x0a\x3c\x2f\x56\x54\x4b\x46\x69\x6c\x65\x3e\x0a";

constexpr char kBinaryBigendianUint64[] = R"VTP(<?xml version="1.0"?>
<VTKFile type="PolyData" version="1.0" byte_order="BigEndian" header_type="UInt64">
<PolyData>
<FieldData>
<Array type="String" Name="SPACE" NumberOfTuples="1" format="binary">
AAAAAAAAAARSQVMA
</Array>
</FieldData>
<Piece NumberOfPoints="4" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="4">
<PointData>
<DataArray type="Float64" Name="w" format="binary">
AAAAAAAAACAAAAAAAAAAAD/gAAAAAAAAP/AAAAAAAAA/+AAAAAAAAA==
</DataArray>
</PointData>
<CellData>
<DataArray type="Int32" Name="FaceLabel" format="binary">
AAAAAAAAABAAAAAAAAAAAQAAAAAAAAAB
</DataArray>
</CellData>
<Points>
<DataArray type="Float64" Name="Points" NumberOfComponents="3" format="binary">
AAAAAAAAAGAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA/8AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAD/wAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAP/AAAAAAAAA=
</DataArray>
</Points>
<Polys>
<DataArray type="Int64" Name="connectivity" format="binary">
AAAAAAAAAGAAAAAAAAAAAAAAAAAAAAACAAAAAAAAAAEAAAAAAAAAAAAAAAAAAAABAAAAAAAAAAMAAAAAAAAAAAAAAAAAAAADAAAAAAAAAAIAAAAAAAAAAQAAAAAAAAACAAAAAAAAAAM=
</DataArray>
<DataArray type="Int64" Name="offsets" format="binary">
AAAAAAAAACAAAAAAAAAAAwAAAAAAAAAGAAAAAAAAAAkAAAAAAAAADA==
</DataArray>
</Polys>
</Piece>
</PolyData>
</VTKFile>
)VTP";

namespace {

struct Fixture {
  const char* name;
  std::string bytes;
};

std::vector<Fixture> vtk_fixtures() {
  return {{"ascii", std::string(kAscii, sizeof kAscii - 1)},
          {"binary_zlib", std::string(kBinaryZlib, sizeof kBinaryZlib - 1)},
          {"binary", std::string(kBinary, sizeof kBinary - 1)},
          {"appended_base64_zlib", std::string(kAppendedBase64Zlib, sizeof kAppendedBase64Zlib - 1)},
          {"appended_raw", std::string(kAppendedRaw, sizeof kAppendedRaw - 1)},
          {"appended_raw_zlib_bigendian_uint64",
           std::string(kAppendedRawZlibBigendianUint64, sizeof kAppendedRawZlibBigendianUint64 - 1)},
          {"binary_bigendian_uint64", std::string(kBinaryBigendianUint64, sizeof kBinaryBigendianUint64 - 1)}};
}

void expect_tetrahedron(const PolyData& p, const std::string& name) {
  SCOPED_TRACE(name);
  ASSERT_EQ(p.points.size(), 4u);
  EXPECT_EQ(p.points[0], Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(p.points[1], Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(p.points[2], Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(p.points[3], Eigen::Vector3d(0, 0, 1));
  const std::vector<std::vector<std::int64_t>> polys = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  EXPECT_EQ(p.polys, polys);
  EXPECT_TRUE(p.lines.empty());
  ASSERT_EQ(p.point_data.count("w"), 1u);
  EXPECT_EQ(p.point_data.at("w").values, (std::vector<double>{0, 0.5, 1, 1.5}));
  EXPECT_EQ(p.point_data.at("w").type, "Float64");
  ASSERT_EQ(p.cell_data.count("FaceLabel"), 1u);
  EXPECT_EQ(p.cell_data.at("FaceLabel").values, (std::vector<double>{0, 1, 0, 1}));
  EXPECT_EQ(p.cell_data.at("FaceLabel").type, "Int32");
  ASSERT_EQ(p.field_strings.count("SPACE"), 1u);
  EXPECT_EQ(p.field_strings.at("SPACE"), std::vector<std::string>{"RAS"});
}

}  // namespace

TEST(VtpRead, EveryEncodingVtkWritesGivesTheSameTetrahedron) {
  for (const Fixture& f : vtk_fixtures())
    expect_tetrahedron(read_vtp(write_text(std::string(f.name) + ".vtp", f.bytes)), f.name);
}

TEST(VtpRead, CompressedHeaderAndBlocksInOneBase64RunReadTheSame) {
  // VTK encodes a compressed array's header and its blocks as two base64 runs (the first one
  // padded); other writers encode them as one. Re-encode every array of VTK's file as one run.
  const std::string vtk_file(kBinaryZlib, sizeof kBinaryZlib - 1);
  std::string joined;
  std::size_t pos = 0, arrays = 0;
  while (true) {
    const std::size_t open = vtk_file.find("format=\"binary\">", pos);
    if (open == std::string::npos) break;
    const std::size_t begin = vtk_file.find('>', open) + 1;
    const std::size_t end = vtk_file.find('<', begin);
    const std::string text = vtk_file.substr(begin, end - begin);
    ASSERT_NE(text.find("=="), std::string::npos) << "expected two runs, the first padded: " << text;
    Base64Decoder decoder(text);
    decoder.fill(text.size());  // decodes everything there is, then reports the shortfall
    joined += vtk_file.substr(pos, begin - pos) + "\n" + base64_encode(decoder.available()) + "\n";
    pos = end;
    ++arrays;
  }
  joined += vtk_file.substr(pos);
  EXPECT_GE(arrays, 6u);
  EXPECT_EQ(joined.find("=eJ"), std::string::npos) << "a padded header run is left";  // zlib: "eJ"
  expect_tetrahedron(read_vtp(write_text("joined.vtp", joined)), "joined");
}

TEST(VtpRead, RealSurfaceCountsBoxAndUnitNormals) {
  if (!have_data()) GTEST_SKIP() << "no " << aorta_dir();
  const PolyData p = read_vtp(aorta_dir() / "aorta-surface.vtp");
  ASSERT_EQ(p.points.size(), 6468u);
  ASSERT_EQ(p.polys.size(), 12932u);
  for (const auto& f : p.polys) ASSERT_EQ(f.size(), 3u);
  // The surface is the level set's iso-surface on its grid, so every vertex lies inside the
  // grid's RAS box (data README): x = 156.445 + 0.878906 i, i < 157; y = 24.6094 + 0.878906 j,
  // j < 393; z = 1.50009 k, k < 34. Tolerance 1e-3 mm: float32 storage.
  const Eigen::Vector3d lo(156.445, 24.6094, 0.0);
  const Eigen::Vector3d hi(156.445 + 0.878906 * 156, 24.6094 + 0.878906 * 392, 1.50009 * 33);
  double min_norm = 1e300, max_norm = 0;
  for (const auto& q : p.points) {
    for (int c = 0; c < 3; ++c) {
      ASSERT_GE(q[c], lo[c] - 1e-3);
      ASSERT_LE(q[c], hi[c] + 1e-3);
    }
    min_norm = std::min(min_norm, q.norm());
    max_norm = std::max(max_norm, q.norm());
  }
  // VTK stored the range of the point norms as RangeMin/RangeMax="231.6417645"/"291.85512307".
  EXPECT_NEAR(min_norm, 231.6417645, 1e-6);
  EXPECT_NEAR(max_norm, 291.85512307, 1e-6);
  EXPECT_EQ(p.point_normals, "Normals_");
  ASSERT_EQ(p.point_data.count("Normals_"), 1u);
  const DataArray& n = p.point_data.at("Normals_");
  EXPECT_EQ(n.components, 3);
  ASSERT_EQ(n.tuples(), 6468u);
  for (std::size_t i = 0; i < n.tuples(); ++i)
    ASSERT_NEAR(Eigen::Vector3d(n.values[3 * i], n.values[3 * i + 1], n.values[3 * i + 2]).norm(), 1.0, 1e-4) << i;
  ASSERT_EQ(p.point_data.count("Scalars_"), 1u);
  EXPECT_EQ(p.point_data.at("Scalars_").tuples(), 6468u);
  for (const auto& f : p.polys)
    for (auto i : f) ASSERT_LT(i, 6468);
}

TEST(VtpRead, RealCentrelineLinesAndRadii) {
  if (!have_data()) GTEST_SKIP() << "no " << aorta_dir();
  const PolyData p = read_vtp(aorta_dir() / "aorta-centerline.vtp");
  ASSERT_EQ(p.points.size(), 409u);
  ASSERT_EQ(p.lines.size(), 2u);
  EXPECT_TRUE(p.polys.empty());
  // Offsets VTK stored: RangeMin="211" RangeMax="409", so the lines hold 211 and 198 points.
  EXPECT_EQ(p.lines[0].size(), 211u);
  EXPECT_EQ(p.lines[1].size(), 198u);
  const DataArray& r = p.point_data.at("MaximumInscribedSphereRadius");
  ASSERT_EQ(r.tuples(), 409u);
  const auto [lo, hi] = std::minmax_element(r.values.begin(), r.values.end());
  EXPECT_GE(*lo, 2.77);
  EXPECT_LE(*hi, 7.58);
  // Exact range as VTK recorded it (RangeMin="2.7758680852" RangeMax="7.5780218521").
  EXPECT_NEAR(*lo, 2.7758680852, 1e-9);
  EXPECT_NEAR(*hi, 7.5780218521, 1e-9);
}

TEST(VtpRead, RealBranchesCellData) {
  if (!have_data()) GTEST_SKIP() << "no " << aorta_dir();
  const PolyData p = read_vtp(aorta_dir() / "aorta-centerline-branches.vtp");
  ASSERT_EQ(p.points.size(), 417u);
  ASSERT_EQ(p.lines.size(), 6u);
  std::size_t points_in_lines = 0;
  for (const auto& l : p.lines) points_in_lines += l.size();
  EXPECT_EQ(points_in_lines, 417u);  // last offset VTK stored: RangeMax="417"
  // Ranges VTK stored: GroupIds 0..3, TractIds 0..2, CenterlineIds 0..1, Blanking 0..1.
  for (const auto& [name, hi] : std::map<std::string, double>{{"GroupIds", 3}, {"TractIds", 2}, {"CenterlineIds", 1}, {"Blanking", 1}}) {
    ASSERT_EQ(p.cell_data.count(name), 1u) << name;
    const DataArray& a = p.cell_data.at(name);
    EXPECT_EQ(a.tuples(), 6u) << name;
    EXPECT_EQ(a.type, "Int32");
    EXPECT_EQ(*std::min_element(a.values.begin(), a.values.end()), 0) << name;
    EXPECT_EQ(*std::max_element(a.values.begin(), a.values.end()), hi) << name;
  }
}

TEST(VtpRead, PiecesStripsVertsAndCellDataAlignment) {
  // Two pieces. Piece 0: 4 points, one vertex cell, one line, one strip of 4 points (two
  // triangles), one triangle. Piece 1: 3 points, one triangle. Cell array c numbers the file's
  // cells in VTK order (verts, lines, strips, polys) per piece.
  const std::string xml = R"(<?xml version="1.0"?>
<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">
 <PolyData>
  <Piece NumberOfPoints="4" NumberOfVerts="1" NumberOfLines="1" NumberOfStrips="1" NumberOfPolys="1">
   <CellData><DataArray type="Float32" Name="c" format="ascii">10 11 12 13</DataArray></CellData>
   <PointData><DataArray type="UInt8" Name="u" format="ascii">1 2 3 4</DataArray></PointData>
   <Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0  1 0 0  0 1 0  1 1 0</DataArray></Points>
   <Verts><DataArray type="Int32" Name="connectivity" format="ascii">3</DataArray>
          <DataArray type="Int32" Name="offsets" format="ascii">1</DataArray></Verts>
   <Lines><DataArray type="Int32" Name="connectivity" format="ascii">0 3</DataArray>
          <DataArray type="Int32" Name="offsets" format="ascii">2</DataArray></Lines>
   <Strips><DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3</DataArray>
           <DataArray type="Int32" Name="offsets" format="ascii">4</DataArray></Strips>
   <Polys><DataArray type="Int32" Name="connectivity" format="ascii">1 3 2</DataArray>
          <DataArray type="Int32" Name="offsets" format="ascii">3</DataArray></Polys>
  </Piece>
  <Piece NumberOfPoints="3" NumberOfPolys="1">
   <CellData><DataArray type="Float32" Name="c" format="ascii">20</DataArray></CellData>
   <PointData><DataArray type="UInt8" Name="u" format="ascii">5 6 7</DataArray></PointData>
   <Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">5 5 5  6 5 5  5 6 5</DataArray></Points>
   <Polys><DataArray type="Int64" Name="connectivity" format="ascii">0 1 2</DataArray>
          <DataArray type="Int64" Name="offsets" format="ascii">3</DataArray></Polys>
  </Piece>
 </PolyData>
</VTKFile>
)";
  const PolyData p = read_vtp(write_text("pieces.vtp", xml));
  ASSERT_EQ(p.points.size(), 7u);
  EXPECT_EQ(p.points[4], Eigen::Vector3d(5, 5, 5));
  EXPECT_EQ(p.lines, (std::vector<std::vector<std::int64_t>>{{0, 3}}));
  // Polys: piece 0's triangle, then its strip as (0 1 2) and (2 1 3) (every other one flipped
  // to keep the strip's orientation), then piece 1's triangle shifted by 4 points.
  EXPECT_EQ(p.polys, (std::vector<std::vector<std::int64_t>>{{1, 3, 2}, {0, 1, 2}, {2, 1, 3}, {4, 5, 6}}));
  // The vertex cell's tuple (10) is dropped; the strip's (12) repeats for its two triangles.
  EXPECT_EQ(p.cell_data.at("c").values, (std::vector<double>{11, 13, 12, 12, 20}));
  EXPECT_EQ(p.point_data.at("u").values, (std::vector<double>{1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(p.point_data.at("u").type, "UInt8");
}

// ------------------------------------------------------------------------------------------------
// Round trips

namespace {

PolyData sample_polydata(int n) {
  PolyData p;
  for (int i = 0; i < n; ++i)
    p.points.emplace_back(std::sin(i) * 100.0 / 3.0, std::cos(i * 0.7) * 1e-7, i * 0.1 - 1e-300);
  for (int i = 0; i + 2 < n; i += 3) p.polys.push_back({i, i + 1, i + 2});
  p.polys.push_back({0, 1, 2, 3});  // a quad stays a quad
  p.lines.push_back({0, 1, 2, 3, 4});
  p.lines.push_back({5, 6});
  DataArray& v = p.point_data["vec"];
  v.components = 3;
  for (int i = 0; i < 3 * n; ++i) v.values.push_back(1.0 / (i + 1));
  p.point_normals = "vec";
  DataArray& id = p.cell_data["id"];
  id.type = "Int32";
  for (std::size_t i = 0; i < p.lines.size() + p.polys.size(); ++i) id.values.push_back(static_cast<double>(i) - 3);
  DataArray& w = p.cell_data["weight"];
  for (std::size_t i = 0; i < p.lines.size() + p.polys.size(); ++i) w.values.push_back(std::sqrt(i + 0.5));
  DataArray& f = p.field_data["scale"];
  f.components = 2;
  f.values = {0.1, -2.5e10, 3, 4};
  p.field_strings["SPACE"] = {"LPS"};
  p.field_strings["names"] = {"a b", "<&>\"", ""};
  return p;
}

void expect_same(const PolyData& a, const PolyData& b) {
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) ASSERT_EQ(a.points[i], b.points[i]) << i;
  EXPECT_EQ(a.polys, b.polys);
  EXPECT_EQ(a.lines, b.lines);
  for (const auto& [x, y] : {std::pair{&a.point_data, &b.point_data}, std::pair{&a.cell_data, &b.cell_data},
                             std::pair{&a.field_data, &b.field_data}}) {
    ASSERT_EQ(x->size(), y->size());
    for (const auto& [name, arr] : *x) {
      ASSERT_EQ(y->count(name), 1u) << name;
      EXPECT_EQ(arr.components, y->at(name).components) << name;
      EXPECT_EQ(arr.values, y->at(name).values) << name;
    }
  }
  EXPECT_EQ(a.field_strings, b.field_strings);
  EXPECT_EQ(a.point_normals, b.point_normals);
}

}  // namespace

TEST(VtpWrite, RoundTripsExactlyInEveryEncodingAndHeader) {
  // 5000 points: 120 kB of Float64 coordinates, several 32 KiB compression blocks.
  const PolyData p = sample_polydata(5000);
  using E = VtpWriteOptions::Encoding;
  for (E e : {E::Ascii, E::Base64, E::Base64Zlib}) {
    for (bool h64 : {false, true}) {
      SCOPED_TRACE(static_cast<int>(e) * 10 + h64);
      VtpWriteOptions o;
      o.encoding = e;
      o.header_uint64 = h64;
      const fs::path path = scratch("rt.vtp");
      write_vtp(path, p, o);
      const PolyData q = read_vtp(path);
      expect_same(p, q);
      EXPECT_EQ(q.cell_data.at("id").type, "Int32");  // integral values kept their type
      EXPECT_EQ(q.cell_data.at("weight").type, "Float64");
      EXPECT_EQ(q.points.size(), 5000u);
    }
  }
  // The default form (compressed) and the bool overload's ascii form.
  for (bool compress : {true, false}) {
    const fs::path path = scratch("rt2.vtp");
    write_vtp(path, p, compress);
    expect_same(p, read_vtp(path));
    const std::string text = read_file_bytes(path, 1 << 30);
    EXPECT_EQ(text.find("vtkZLibDataCompressor") != std::string::npos, compress);
  }
}

TEST(VtpWrite, IntegerTypeHintFallsBackToFloat64WhenValuesDoNotFit) {
  PolyData p;
  p.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  p.polys = {{0, 1, 2}};
  p.point_data["a"] = DataArray{1, {0.5, 1, 2}, "Int32"};     // not integral
  p.point_data["b"] = DataArray{1, {-1, 0, 300}, "UInt8"};    // out of range
  p.point_data["c"] = DataArray{1, {-1, 0, 300}, "Int16"};    // fits
  const fs::path path = scratch("hint.vtp");
  write_vtp(path, p);
  const PolyData q = read_vtp(path);
  EXPECT_EQ(q.point_data.at("a").type, "Float64");
  EXPECT_EQ(q.point_data.at("b").type, "Float64");
  EXPECT_EQ(q.point_data.at("c").type, "Int16");
  for (const char* n : {"a", "b", "c"}) EXPECT_EQ(q.point_data.at(n).values, p.point_data.at(n).values) << n;
}

TEST(VtpWrite, InconsistentDataIsRefusedAndNoFileIsLeft) {
  const fs::path path = scratch("bad-write.vtp");
  fs::remove(path);
  PolyData p;
  p.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  p.polys = {{0, 1, 3}};
  try {
    write_vtp(path, p);
    ADD_FAILURE() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string() + ": polys"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(path));
  p.polys = {{0, 1, 2}};
  p.point_data["x"] = DataArray{1, {1, 2}, ""};  // 2 values for 3 points
  EXPECT_THROW(write_vtp(path, p), FormatError);
  EXPECT_FALSE(fs::exists(path));
}

// ------------------------------------------------------------------------------------------------
// Malformed input

namespace {

// A valid ascii file with one triangle, with pieces replaceable by the tests.
std::string triangle_vtp(const std::string& root_attrs = R"(type="PolyData" version="0.1")",
                         const std::string& connectivity = "0 1 2", const std::string& offsets = "3",
                         const std::string& points = R"(<DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0</DataArray>)") {
  return "<?xml version=\"1.0\"?>\n<VTKFile " + root_attrs +
         ">\n<PolyData>\n<Piece NumberOfPoints=\"3\" NumberOfPolys=\"1\">\n<Points>" + points +
         "</Points>\n<Polys><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">" + connectivity +
         "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">" + offsets +
         "</DataArray></Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n";
}

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

}  // namespace

TEST(VtpMalformed, TheTriangleTemplateIsValid) {
  // Guards the malformed cases below: each differs from this valid file in one place.
  const PolyData p = read_vtp(write_text("ok.vtp", triangle_vtp()));
  EXPECT_EQ(p.polys.size(), 1u);
}

TEST(VtpMalformed, WrongRootTypeAndMarkup) {
  expect_error(write_text("type.vtp", triangle_vtp(R"(type="ImageData")")), "VTKFile type", "ImageData");
  expect_error(write_text("root.vtp", "<?xml version=\"1.0\"?><Other/>"), "VTKFile", "<Other>");
  expect_error(write_text("truncated.vtp", triangle_vtp().substr(0, 200)), "XML");
  expect_error(write_text("mismatch.vtp", replace_once(triangle_vtp(), "</Piece>", "</Peace>")), "XML", "</Peace>");
  expect_error(write_text("empty.vtp", ""), "XML", "no root");
  std::string deep = "<VTKFile type=\"PolyData\">";
  for (int i = 0; i < 200; ++i) deep += "<a>";
  expect_error(write_text("deep.vtp", deep), "XML", "nested deeper");
  expect_error(write_text("compressor.vtp", triangle_vtp(R"(type="PolyData" compressor="vtkLZ4DataCompressor")")),
               "compressor", "vtkLZ4DataCompressor");
  expect_error(write_text("header.vtp", triangle_vtp(R"(type="PolyData" header_type="UInt16")")), "header_type");
}

TEST(VtpMalformed, OffsetsAndIndicesAreValidated) {
  expect_error(write_text("index.vtp", triangle_vtp(R"(type="PolyData")", "0 1 7")), "Polys connectivity",
               "refers to point 7 of 3");
  expect_error(write_text("negative.vtp", triangle_vtp(R"(type="PolyData")", "0 -1 2")), "Polys connectivity");
  expect_error(write_text("offset-end.vtp", triangle_vtp(R"(type="PolyData")", "0 1 2", "4")), "Polys connectivity",
               "holds 3 values, expected 4");
  expect_error(write_text("offset-count.vtp", triangle_vtp(R"(type="PolyData")", "0 1 2", "2 3")), "Polys offsets",
               "more than the 1 values");
  const std::string two = replace_once(triangle_vtp(R"(type="PolyData")", "0 1 2 0 1 2", "3 2"), "NumberOfPolys=\"1\"",
                                       "NumberOfPolys=\"2\"");
  expect_error(write_text("offset-order.vtp", two), "Polys offsets", "less than the previous");
  expect_error(write_text("points.vtp", triangle_vtp(R"(type="PolyData")", "0 1 2", "3",
                                                     R"(<DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 1 0 0</DataArray>)")),
               "Points", "expected 9");
  expect_error(write_text("nan.vtp", triangle_vtp(R"(type="PolyData")", "0 1 x")), "Polys connectivity", "not a number");
}

TEST(VtpMalformed, CountsAreCheckedAgainstLimitsBeforeAllocating) {
  ReadLimits small;
  small.max_elements = 1000;
  const std::string many = replace_once(triangle_vtp(), "NumberOfPoints=\"3\"", "NumberOfPoints=\"1000000\"");
  expect_error(write_text("limit.vtp", many), "NumberOfPoints", "exceeds the limit", small);
  const std::string huge = replace_once(triangle_vtp(), "NumberOfPoints=\"3\"", "NumberOfPoints=\"99999999999999999999\"");
  expect_error(write_text("huge.vtp", huge), "NumberOfPoints");
}

TEST(VtpMalformed, BinaryPayloadErrors) {
  // A compressed file written by us, then damaged in its Points data.
  PolyData p;
  for (int i = 0; i < 2000; ++i) p.points.emplace_back(i, std::sqrt(i), 1.0 / (i + 1));
  p.polys = {{0, 1, 2}};
  const fs::path good = scratch("good.vtp");
  write_vtp(good, p);
  const std::string text = read_file_bytes(good, 1 << 30);
  const std::size_t points = text.find("Name=\"Points\"");
  ASSERT_NE(points, std::string::npos);
  const std::size_t data = text.find('>', points) + 1;
  const std::size_t zstart = text.find("eJ", data);  // zlib streams start with 0x78 0x9c: "eJ" in base64
  ASSERT_NE(zstart, std::string::npos);

  std::string bad_char = text;
  bad_char[zstart + 40] = '*';
  expect_error(write_text("badchar.vtp", bad_char), "Points", "invalid base64 character '*'");

  std::string corrupt = text;
  for (std::size_t i = zstart + 20; i < zstart + 60; ++i) corrupt[i] = corrupt[i] == 'A' ? 'B' : 'A';
  expect_error(write_text("corrupt.vtp", corrupt), "Points block 0");

}

TEST(VtpMalformed, HeadersDeclaringMoreThanPresentAreRefused) {
  // Uncompressed binary, UInt32 header declaring 2^31 bytes of points: "AAAAgA==" is 00 00 00 80.
  const std::string big = triangle_vtp(R"(type="PolyData")", "0 1 2", "3",
                                       R"(<DataArray type="Float64" NumberOfComponents="3" format="binary">AAAAgA==</DataArray>)");
  expect_error(write_text("declares.vtp", big), "Points", "declares 2147483648 bytes");
  // Compressed, header [nblocks=2^30, ...]: "AAAAQA==" is 00 00 00 40.
  const std::string blocks = triangle_vtp(R"(type="PolyData" compressor="vtkZLibDataCompressor")", "0 1 2", "3",
                                          R"(<DataArray type="Float64" NumberOfComponents="3" format="binary">AAAAQA==</DataArray>)");
  expect_error(write_text("blocks.vtp", blocks), "Points compression header", "1073741824 blocks");
  // Appended offset beyond the appended section.
  const std::string appended = replace_once(
      triangle_vtp(R"(type="PolyData")", "0 1 2", "3",
                   R"(<DataArray type="Float64" NumberOfComponents="3" format="appended" offset="999"/>)"),
      "</VTKFile>", "<AppendedData encoding=\"raw\">_abc</AppendedData></VTKFile>");
  expect_error(write_text("appended.vtp", appended), "Points", "offset 999 beyond");
  // Appended data cut short: a raw UInt32 header says 72 bytes, 4 follow.
  const std::string cut = replace_once(
      triangle_vtp(R"(type="PolyData")", "0 1 2", "3",
                   R"(<DataArray type="Float64" NumberOfComponents="3" format="appended" offset="0"/>)"),
      "</VTKFile>", std::string("<AppendedData encoding=\"raw\">_") + std::string("\x48\0\0\0", 4) + "abcd");
  expect_error(write_text("cut.vtp", cut), "Points", "declares 72 bytes");
}
