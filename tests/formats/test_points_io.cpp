// Points from files (formats/points_io.hpp): 3D Slicer markups in RAS and LPS, CSV with and
// without a header, legacy .fcsv, and malformed files naming the file and the field.
#include <gtest/gtest.h>

#include "formats/frame.hpp"
#include "formats/points_io.hpp"
#include "tests/formats/volume_fixtures.hpp"

using namespace endoproto;
using namespace endoproto::test;

namespace {

// Truth of every file below: these LPS points (decimals exact in binary or not: the files hold
// the shortest decimal, so the tolerance is 1e-12 mm).
const std::vector<Eigen::Vector3d> kLps = {{10.5, -20.25, 30}, {-1.125, 2.5, -3.75}, {0.1, 0.2, 0.3}};

std::string num(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

// A markups file in `frame`: the points split over two markups (a fiducial list and a curve),
// as Slicer writes a scene's markups, with one undefined point that must be skipped.
std::string markups(Frame frame, bool state_frame = true) {
  std::string cps[2];
  for (std::size_t i = 0; i < kLps.size(); ++i) {
    const Eigen::Vector3d p = convert_point(kLps[i], Frame::LPS, frame);
    std::string& s = cps[i < 2 ? 0 : 1];
    s += std::string(s.empty() ? "" : ",") + "{\"id\": \"" + std::to_string(i + 1) + "\", \"position\": [" + num(p.x()) +
         ", " + num(p.y()) + ", " + num(p.z()) + "], \"positionStatus\": \"defined\"}";
  }
  cps[1] += ", {\"id\": \"9\", \"position\": [0, 0, 0], \"positionStatus\": \"undefined\"}";
  const std::string cs = state_frame ? std::string("\"coordinateSystem\": \"") + frame_name(frame) + "\", " : "";
  return "{\"@schema\": \"https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/"
         "Schema/markups-schema-v1.0.3.json#\", \"markups\": ["
         "{\"type\": \"Fiducial\", " + cs + "\"coordinateUnits\": \"mm\", \"controlPoints\": [" + cps[0] + "]},"
         "{\"type\": \"Curve\", " + cs + "\"controlPoints\": [" + cps[1] + "]}]}";
}

void expect_points(const std::vector<Eigen::Vector3d>& got, const std::vector<Eigen::Vector3d>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_LT((got[i] - want[i]).norm(), 1e-12) << i;
}

}  // namespace

TEST(PointsIo, MarkupsInRasAndLpsGiveTheSameLpsPoints) {
  ScratchDir dir("points");
  write_all(dir / "ras.mrk.json", markups(Frame::RAS));
  write_all(dir / "lps.mrk.json", markups(Frame::LPS));
  write_all(dir / "default.mrk.json", markups(Frame::LPS, false));  // no coordinateSystem: LPS
  expect_points(read_points(dir / "ras.mrk.json"), kLps);
  expect_points(read_points(dir / "lps.mrk.json"), kLps);
  expect_points(read_points(dir / "default.mrk.json"), kLps);
  // Micrometres.
  write_all(dir / "um.mrk.json", "{\"markups\": [{\"type\": \"Fiducial\", \"coordinateUnits\": \"um\", "
                                 "\"controlPoints\": [{\"position\": [1000, -2500, 500]}]}]}");
  expect_points(read_points(dir / "um.mrk.json"), {{1, -2.5, 0.5}});
}

TEST(PointsIo, CsvWithAndWithoutHeader) {
  ScratchDir dir("points");
  std::string plain = "# seeds\n", lps = "label,x,y,z\n", ras = "R,A,S\n", semi;
  for (std::size_t i = 0; i < kLps.size(); ++i) {
    const Eigen::Vector3d& p = kLps[i];
    plain += num(p.x()) + ", " + num(p.y()) + ", " + num(p.z()) + "\r\n";
    lps += "seed " + std::to_string(i) + "," + num(p.x()) + "," + num(p.y()) + "," + num(p.z()) + "\n";
    ras += num(-p.x()) + "," + num(-p.y()) + "," + num(p.z()) + "\n\n";
    semi += num(p.x()) + ";" + num(p.y()) + ";" + num(p.z()) + "\n";
  }
  write_all(dir / "plain.csv", plain);
  write_all(dir / "lps.csv", lps);
  write_all(dir / "ras.CSV", ras);
  write_all(dir / "semi.csv", semi);
  expect_points(read_points(dir / "plain.csv"), kLps);
  expect_points(read_points(dir / "lps.csv"), kLps);
  expect_points(read_points(dir / "ras.CSV"), kLps);
  expect_points(read_points(dir / "semi.csv"), kLps);
}

TEST(PointsIo, LegacyFcsvIsRasUnlessItSaysLps) {
  ScratchDir dir("points");
  std::string ras = "# Markups fiducial file version = 4.11\n# CoordinateSystem = 0\n"
                    "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n";
  std::string lps = "# CoordinateSystem = LPS\n";
  for (std::size_t i = 0; i < kLps.size(); ++i) {
    const Eigen::Vector3d& p = kLps[i];
    ras += "vtkMRMLMarkupsFiducialNode_" + std::to_string(i) + "," + num(-p.x()) + "," + num(-p.y()) + "," + num(p.z()) +
           ",0,0,0,1,1,1,0,F-" + std::to_string(i + 1) + ",,\n";
    lps += "id" + std::to_string(i) + "," + num(p.x()) + "," + num(p.y()) + "," + num(p.z()) + ",0,0,0,1,1,1,0,F,,\n";
  }
  write_all(dir / "ras.fcsv", ras);
  write_all(dir / "lps.fcsv", lps);
  expect_points(read_points(dir / "ras.fcsv"), kLps);
  expect_points(read_points(dir / "lps.fcsv"), kLps);
}

// Each malformed file: FormatError naming the file and the field at fault.
TEST(PointsIo, MalformedFilesNameFileAndField) {
  ScratchDir dir("points");
  const auto bad = [&](const std::string& name, const std::string& bytes) {
    write_all(dir / name, bytes);
    return format_error_of([&] { read_points(dir / name); });
  };
  const std::string full = markups(Frame::RAS);
  EXPECT_NAMES(bad("cut.mrk.json", full.substr(0, full.size() / 2)), "cut.mrk.json", "JSON");
  EXPECT_NAMES(bad("empty.mrk.json", ""), "empty.mrk.json", "JSON");
  EXPECT_NAMES(bad("none.mrk.json", "{\"markups\": []}"), "none.mrk.json", "controlPoints");
  EXPECT_NAMES(bad("nomk.mrk.json", "{\"points\": []}"), "nomk.mrk.json", "markups");
  EXPECT_NAMES(bad("str.mrk.json", "{\"markups\": [{\"controlPoints\": [{\"position\": [1, \"2\", 3]}]}]}"),
               "str.mrk.json", "markups[0].controlPoints[0].position");
  EXPECT_NAMES(bad("two.mrk.json", "{\"markups\": [{\"controlPoints\": [{\"position\": [1, 2]}]}]}"),
               "two.mrk.json", "markups[0].controlPoints[0].position");
  EXPECT_NAMES(bad("cps.mrk.json", "{\"markups\": [{\"controlPoints\": {\"position\": [1, 2, 3]}}]}"),
               "cps.mrk.json", "markups[0].controlPoints");
  EXPECT_NAMES(bad("frame.mrk.json", "{\"markups\": [{\"coordinateSystem\": \"IJK\", \"controlPoints\": []}]}"),
               "frame.mrk.json", "markups[0].coordinateSystem");
  EXPECT_NAMES(bad("unit.mrk.json", "{\"markups\": [{\"coordinateUnits\": \"cm\", \"controlPoints\": []}]}"),
               "unit.mrk.json", "markups[0].coordinateUnits");
  // JSON has no NaN: written as a string it is a wrong type, and a number too large for a
  // double is refused by the parser.
  EXPECT_NAMES(bad("nan.mrk.json", "{\"markups\": [{\"controlPoints\": [{\"position\": [\"NaN\", 2, 3]}]}]}"),
               "nan.mrk.json", "markups[0].controlPoints[0].position");
  EXPECT_NAMES(bad("inf.mrk.json", "{\"markups\": [{\"controlPoints\": [{\"position\": [1e999, 2, 3]}]}]}"),
               "inf.mrk.json", "JSON");
  EXPECT_NAMES(bad("deep.mrk.json", std::string(100, '[') + std::string(100, ']')), "deep.mrk.json", "JSON");

  EXPECT_NAMES(bad("empty.csv", ""), "empty.csv", "points");
  EXPECT_NAMES(bad("header-only.csv", "x,y,z\n"), "header-only.csv", "points");
  EXPECT_NAMES(bad("nan.csv", "1,2,3\n4,nan,6\n"), "nan.csv", "line 2");
  EXPECT_NAMES(bad("word.csv", "1,2,3\n4,five,6\n"), "word.csv", "line 2");
  EXPECT_NAMES(bad("short.csv", "1,2,3\n4,5\n"), "short.csv", "line 2");
  EXPECT_NAMES(bad("wide.csv", "1,2,3,4\n"), "wide.csv", "line 1");
  EXPECT_NAMES(bad("cols.csv", "a,b,c\n1,2,3\n"), "cols.csv", "line 1");
  EXPECT_NAMES(bad("hdr-short.csv", "x,y,z\n1,2\n"), "hdr-short.csv", "line 2");
  EXPECT_NAMES(bad("cs.fcsv", "# CoordinateSystem = IJK\n1,2,3,4\n"), "cs.fcsv", "CoordinateSystem");
  EXPECT_NE(format_error_of([&] { read_points(dir / "absent.csv"); }).find("absent.csv"), std::string::npos);
  EXPECT_NAMES(format_error_of([&] { read_points(dir / "scan.mha"); }), "scan.mha", "extension");
}

TEST(PointsIo, RecognisesPointsFilesByExtension) {
  for (const char* p : {"a.mrk.json", "b.MRK.JSON", "dir/c.csv", "d.fcsv"}) EXPECT_TRUE(is_points_file(p)) << p;
  for (const char* p : {"1,2,3", "a.json", "b.mha", "c.mrk", "csv"}) EXPECT_FALSE(is_points_file(p)) << p;
}
