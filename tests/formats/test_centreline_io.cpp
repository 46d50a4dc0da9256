// Centreline encodings: round trips (.vtp .csv .json exact, .mrk.json positions and radii), frames,
// the real VMTK centreline of the shared aorta data, and malformed inputs whose errors must name
// the file and the field.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <random>
#include <sstream>

#include "formats/centreline.hpp"
#include "formats/centreline_io/centreline_io.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/vtk/polydata.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using Eigen::Vector3d;

namespace {

const endoproto::testing::ScratchFolder kScratch("centreline-io");

fs::path scratch(const std::string& name) { return kScratch.root() / name; }

const fs::path kAorta = fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta";

std::string slurp(const fs::path& p) { return read_file_bytes(p, 1 << 26); }

void put(const fs::path& p, const std::string& text) { write_file_atomic(p, text); }

// A fresh scratch file without the atomic writer's fsync, for the many mutated inputs
// (overwriting one file would make the file system flush it on every truncation).
void put_fast(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  }
  return "(no FormatError)";
}

#define EXPECT_MESSAGE_HAS(message, text) \
  EXPECT_NE((message).find(text), std::string::npos) << "message: " << (message) << "\nexpected: " << (text)

// A Y graph with curved, irrational coordinates and varying radii, so that every digit matters.
Centreline y_graph() {
  auto arc_points = [](const Vector3d& a, const Vector3d& b, const Vector3d& bulge, int n, double r0) {
    std::vector<CentrelinePoint> pts;
    for (int i = 0; i <= n; ++i) {
      const double t = static_cast<double>(i) / n;
      CentrelinePoint p;
      p.position_mm = a + (b - a) * t + bulge * std::sin(std::numbers::pi * t);
      p.radius_mm = r0 + 0.3 * std::sin(1.7 * i + 0.1);
      pts.push_back(p);
    }
    return pts;
  };
  const Vector3d s(-31.415926535, 12.718281828, 104.1421356), j(-30.1, 20.2, 141.7);
  Centreline c;
  c.branches.resize(3);
  c.branches[0].points = arc_points(s, j, {0.7, -0.3, 0.0}, 17, 6.1);
  c.branches[1].points = arc_points(j, {-15.3, 27.9, 170.05}, {0.0, 1.1, -0.4}, 11, 3.7);
  c.branches[2].points = arc_points(j, {-44.4, 25.1, 168.8}, {0.9, 0.0, 0.2}, 13, 3.2);
  build_nodes(c);
  return c;
}

void expect_same(const Centreline& a, const Centreline& b, double tol) {
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  ASSERT_EQ(a.branches.size(), b.branches.size());
  for (std::size_t n = 0; n < a.nodes.size(); ++n) {
    EXPECT_EQ(a.nodes[n].kind, b.nodes[n].kind) << n;
    EXPECT_LE((a.nodes[n].position_mm - b.nodes[n].position_mm).cwiseAbs().maxCoeff(), tol) << n;
  }
  for (std::size_t k = 0; k < a.branches.size(); ++k) {
    const auto& x = a.branches[k];
    const auto& y = b.branches[k];
    EXPECT_EQ(x.start_node, y.start_node) << k;
    EXPECT_EQ(x.end_node, y.end_node) << k;
    ASSERT_EQ(x.points.size(), y.points.size()) << k;
    for (std::size_t i = 0; i < x.points.size(); ++i) {
      const auto& p = x.points[i];
      const auto& q = y.points[i];
      EXPECT_LE((p.position_mm - q.position_mm).cwiseAbs().maxCoeff(), tol) << k << "/" << i;
      EXPECT_LE(std::abs(p.radius_mm - q.radius_mm), tol) << k << "/" << i;
      EXPECT_LE(std::abs(p.arc_mm - q.arc_mm), tol) << k << "/" << i;
      EXPECT_LE((p.tangent - q.tangent).cwiseAbs().maxCoeff(), tol) << k << "/" << i;
    }
  }
}

double polyline_length(const CentrelineBranch& b) {
  double s = 0.0;
  for (std::size_t i = 1; i < b.points.size(); ++i) s += (b.points[i].position_mm - b.points[i - 1].position_mm).norm();
  return s;
}

// The CSV our writer produces for the Y graph, for editing into malformed variants.
std::string y_csv() {
  const fs::path p = scratch("base.csv");
  write_centreline(p, y_graph());
  return slurp(p);
}

std::string replace_line(const std::string& text, int line_no, const std::string& replacement) {
  std::istringstream in(text);
  std::string line, out;
  for (int n = 1; std::getline(in, line); ++n) out += (n == line_no ? replacement : line) + "\n";
  return out;
}

std::string line_of(const std::string& text, int line_no) {
  std::istringstream in(text);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n)
    if (n == line_no) return line;
  return {};
}

}  // namespace

// ---- round trips ---------------------------------------------------------------------------

TEST(CentrelineIo, RoundTripsExactly) {
  // Truth: the graph written. Tolerances: 1e-12 mm for .vtp/.json (doubles), exact for .csv
  // (shortest round-trip decimal text).
  const Centreline c = y_graph();
  ASSERT_EQ(c.nodes.size(), 4u);
  for (const auto& [name, tol] : {std::pair{"y.vtp", 1e-12}, std::pair{"y.json", 1e-12}, std::pair{"y.csv", 0.0}}) {
    SCOPED_TRACE(name);
    const fs::path p = scratch(name);
    write_centreline(p, c);
    expect_same(read_centreline(p), c, tol);
  }
}

TEST(CentrelineIo, RasFilesReadBackAsTheSameLpsCentreline) {
  const Centreline c = y_graph();
  const Vector3d p0 = c.branches[0].points[0].position_mm;
  CentrelineWriteOptions ras;
  ras.file_frame = Frame::RAS;
  for (const auto* name : {"ras.vtp", "ras.json", "ras.csv"}) {
    SCOPED_TRACE(name);
    const fs::path p = scratch(name);
    write_centreline(p, c, ras);
    // The tag in the file wins over the reader's default frame.
    CentrelineReadOptions lps_default;
    lps_default.file_frame = Frame::LPS;
    expect_same(read_centreline(p, lps_default), c, 1e-12);
  }
  // The coordinates on disk really are RAS: (x, y, z)_RAS = (-x, -y, z)_LPS.
  const auto raw = vtk::read_vtp(scratch("ras.vtp"));
  EXPECT_EQ(raw.points[0], Vector3d(-p0.x(), -p0.y(), p0.z()));
  ASSERT_EQ(raw.field_strings.count("SPACE"), 1u);
  EXPECT_EQ(raw.field_strings.at("SPACE").at(0), "RAS");
  const auto j = nlohmann::json::parse(slurp(scratch("ras.json")));
  EXPECT_EQ(j["frame"], "RAS");
  EXPECT_EQ(j["branches"][0]["points"][0][0].get<double>(), -p0.x());
  EXPECT_EQ(j["branches"][0]["points"][0][1].get<double>(), -p0.y());
  const std::string csv = slurp(scratch("ras.csv"));
  EXPECT_EQ(line_of(csv, 1), "# endoproto centreline, frame: RAS, units: mm");
}

TEST(CentrelineIo, VtpWithoutTagUsesTheCallersFrame) {
  // A VMTK-style file: lines and a radius array only, no tag, no graph arrays.
  vtk::PolyData pd;
  for (int i = 0; i < 5; ++i) pd.points.push_back(Vector3d(10.0 + i, 20.0, 30.0 + 2 * i));
  pd.lines = {{0, 1, 2, 3, 4}};
  pd.point_data["MaximumInscribedSphereRadius"].values = {3, 3.1, 3.2, 3.3, 3.4};
  const fs::path p = scratch("untagged.vtp");
  vtk::write_vtp(p, pd);
  CentrelineReadOptions o;
  o.file_frame = Frame::RAS;
  const Centreline c = read_centreline(p, o);
  ASSERT_EQ(c.branches.size(), 1u);
  EXPECT_EQ(c.branches[0].points[2].position_mm, Vector3d(-12.0, -20.0, 34.0));
  EXPECT_EQ(c.branches[0].points[4].radius_mm, 3.4);
  // Rebuilt graph: analytic arc of a straight line of 4 steps of sqrt(5) mm.
  EXPECT_NEAR(c.branches[0].points.back().arc_mm, 4.0 * std::sqrt(5.0), 1e-12);
  EXPECT_EQ(c.nodes.size(), 2u);
  EXPECT_EQ(c.nodes[c.branches[0].start_node].kind, NodeKind::Source);
}

TEST(CentrelineIo, VtpRadiusFallsBackToRadiusThenZero) {
  vtk::PolyData pd;
  for (int i = 0; i < 3; ++i) pd.points.push_back(Vector3d(i, 0, 0));
  pd.lines = {{0, 1, 2}};
  pd.point_data["Radius"].values = {1.5, 1.25, 1.0};
  const fs::path p = scratch("radius-alt.vtp");
  vtk::write_vtp(p, pd);
  EXPECT_EQ(read_centreline(p).branches[0].points[1].radius_mm, 1.25);
  pd.point_data.clear();
  vtk::write_vtp(p, pd);
  EXPECT_EQ(read_centreline(p).branches[0].points[1].radius_mm, 0.0);
}

TEST(CentrelineIo, CsvLayoutIsTheDocumentedOne) {
  const std::string csv = y_csv();
  EXPECT_EQ(line_of(csv, 1), "# endoproto centreline, frame: LPS, units: mm");
  EXPECT_EQ(line_of(csv, 2), "branch,index,x_mm,y_mm,z_mm,radius_mm,arc_mm,tx,ty,tz");
  EXPECT_EQ(line_of(csv, 3).rfind("0,0,-31.415926535,12.718281828,104.1421356,", 0), 0u) << line_of(csv, 3);
}

TEST(CentrelineIo, CsvColumnsByNameWithoutArcAndTangent) {
  // Columns reordered, an extra one, no arc/tangent: these are recomputed. Truth: a straight
  // line along +y, steps of 2 mm.
  const fs::path p = scratch("hand.csv");
  put(p,
      "# exported by hand, frame: RAS\n"
      "radius_mm,x_mm,y_mm,z_mm,note,index,branch\n"
      "2.5, 1, 0, 5, a, 0, 0\n"
      "2.5, 1, 2, 5, b, 1, 0\r\n"
      "2.0, 1, 4, 5, c, 2, 0\n"
      "\n");
  const Centreline c = read_centreline(p);
  ASSERT_EQ(c.branches.size(), 1u);
  ASSERT_EQ(c.branches[0].points.size(), 3u);
  EXPECT_EQ(c.branches[0].points[1].position_mm, Vector3d(-1, -2, 5));  // RAS -> LPS
  EXPECT_EQ(c.branches[0].points[2].radius_mm, 2.0);
  EXPECT_NEAR(c.branches[0].points[2].arc_mm, 4.0, 1e-12);
  EXPECT_NEAR((c.branches[0].points[0].tangent - Vector3d(0, -1, 0)).norm(), 0.0, 1e-15);
}

TEST(CentrelineIo, MarkupsCurvesAsSlicerExpectsThem) {
  const Centreline c = y_graph();
  for (Frame f : {Frame::LPS, Frame::RAS}) {
    SCOPED_TRACE(frame_name(f));
    const fs::path p = scratch(std::string("y-") + frame_name(f) + ".mrk.json");
    CentrelineWriteOptions o;
    o.file_frame = f;
    write_centreline(p, c, o);
    const auto j = nlohmann::json::parse(slurp(p));
    EXPECT_NE(j["@schema"].get<std::string>().find("markups-schema-v1.0.3.json"), std::string::npos);
    ASSERT_EQ(j["markups"].size(), c.branches.size());
    for (std::size_t b = 0; b < c.branches.size(); ++b) {
      const auto& m = j["markups"][b];
      const auto& pts = c.branches[b].points;
      EXPECT_EQ(m["type"], "Curve");
      EXPECT_EQ(m["coordinateSystem"], frame_name(f));
      EXPECT_EQ(m["coordinateUnits"], "mm");
      ASSERT_EQ(m["controlPoints"].size(), pts.size());
      const double s = f == Frame::RAS ? -1.0 : 1.0;
      const auto& last = m["controlPoints"].back();
      EXPECT_EQ(last["position"][0].get<double>(), s * pts.back().position_mm.x());
      EXPECT_EQ(last["position"][1].get<double>(), s * pts.back().position_mm.y());
      EXPECT_EQ(last["position"][2].get<double>(), pts.back().position_mm.z());
      EXPECT_EQ(last["id"], std::to_string(pts.size()));
      ASSERT_EQ(m["measurements"].size(), 1u);
      EXPECT_EQ(m["measurements"][0]["name"], "Radius");
      ASSERT_EQ(m["measurements"][0]["controlPointValues"].size(), pts.size());
      EXPECT_EQ(m["measurements"][0]["controlPointValues"][3].get<double>(), pts[3].radius_mm);
    }
    // Our own reader rebuilds the same graph from the curves (arcs and tangents recomputed from
    // the same points, so equal to rounding).
    expect_same(read_centreline(p), c, 1e-12);
  }
}

// ---- real data -----------------------------------------------------------------------------

TEST(CentrelineIo, RealVmtkAortaCentreline) {
  // Truth: the data's README (409 points, two polylines of 77.8 and 76.2 mm from a common
  // source, radii 2.78..7.58 mm) and the first point as VTK reads it (RAS, float32).
  CentrelineReadOptions o;
  o.file_frame = Frame::RAS;
  const Centreline c = read_centreline(kAorta / "aorta-centerline.vtp", o);
  ASSERT_EQ(c.branches.size(), 2u);
  EXPECT_EQ(c.point_count(), 409u);
  double rmin = 1e9, rmax = -1e9;
  for (const auto& b : c.branches)
    for (const auto& p : b.points) {
      rmin = std::min(rmin, p.radius_mm);
      rmax = std::max(rmax, p.radius_mm);
    }
  EXPECT_NEAR(rmin, 2.7758, 1e-4);
  EXPECT_NEAR(rmax, 7.5781, 1e-4);
  const double len0 = polyline_length(c.branches[0]), len1 = polyline_length(c.branches[1]);
  EXPECT_NEAR(len0, 77.8, 0.5);
  EXPECT_NEAR(len1, 76.2, 0.5);
  // Arc lengths from the source: both polylines start at it, so arc = polyline length.
  EXPECT_NEAR(c.branches[0].points.back().arc_mm, len0, 1e-9);
  EXPECT_NEAR(c.branches[1].points.back().arc_mm, len1, 1e-9);
  const int s = c.source_node();
  ASSERT_GE(s, 0);
  EXPECT_EQ(c.branches[0].start_node, s);
  EXPECT_EQ(c.branches[1].start_node, s);
  EXPECT_EQ(c.branches[0].points[0].position_mm, c.branches[1].points[0].position_mm);
  EXPECT_NEAR((c.branches[0].points[0].position_mm - Vector3d(-222.0963, -175.86996, 21.673107)).norm(), 0.0, 1e-4);
  EXPECT_EQ(c.nodes.size(), 3u);
  // Tangents point away from the source: the trunk runs towards -y (RAS) = +y (LPS).
  EXPECT_GT(c.branches[0].points[5].tangent.y(), 0.5);
}

TEST(CentrelineIo, RealVmtkAortaBranchesFile) {
  CentrelineReadOptions o;
  o.file_frame = Frame::RAS;
  const Centreline c = read_centreline(kAorta / "aorta-centerline-branches.vtp", o);
  EXPECT_EQ(c.branches.size(), 6u);
  EXPECT_EQ(c.point_count(), 417u);
  const int s = c.source_node();
  ASSERT_GE(s, 0);
  EXPECT_EQ(c.branches[0].start_node, s);
  EXPECT_EQ(c.branches[3].start_node, s);
  // Each centreline is split into three tracts joined end to start: the tract ends are
  // pass-through nodes and the arc runs on across them.
  EXPECT_EQ(c.branches[1].start_node, c.branches[0].end_node);
  EXPECT_EQ(c.nodes[c.branches[0].end_node].kind, NodeKind::Bifurcation);
  EXPECT_EQ(c.branches[1].points.front().arc_mm, c.branches[0].points.back().arc_mm);
  EXPECT_NEAR(c.branches[2].points.back().arc_mm,
              polyline_length(c.branches[0]) + polyline_length(c.branches[1]) + polyline_length(c.branches[2]), 1e-9);
}

TEST(CentrelineIo, RealCentrelineThroughEveryEncoding) {
  CentrelineReadOptions o;
  o.file_frame = Frame::RAS;
  const Centreline c = read_centreline(kAorta / "aorta-centerline.vtp", o);
  for (const auto* name : {"aorta.vtp", "aorta.json", "aorta.csv"}) {
    SCOPED_TRACE(name);
    write_centreline(scratch(name), c);
    expect_same(read_centreline(scratch(name)), c, 1e-12);
  }
}

// ---- malformed input -----------------------------------------------------------------------

TEST(CentrelineIoMalformed, CsvMissingColumn) {
  const fs::path p = scratch("missing-column.csv");
  put(p, replace_line(y_csv(), 2, "branch,index,x_mm,y_mm,z_mm,arc_mm,tx,ty,tz"));
  const std::string m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string());
  EXPECT_MESSAGE_HAS(m, "radius_mm: missing column");
}

TEST(CentrelineIoMalformed, CsvTextInANumber) {
  const std::string base = y_csv();
  std::string row = line_of(base, 17);
  // Replace the sixth field (radius_mm) with text.
  std::vector<std::string> f;
  std::stringstream ss(row);
  for (std::string s; std::getline(ss, s, ',');) f.push_back(s);
  ASSERT_EQ(f.size(), 10u);
  f[5] = "wide";
  std::string bad;
  for (std::size_t i = 0; i < f.size(); ++i) bad += (i ? "," : "") + f[i];
  const fs::path p = scratch("cl.csv");
  put(p, replace_line(base, 17, bad));
  const std::string m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": line 17: radius_mm: not a number");
}

TEST(CentrelineIoMalformed, CsvBranchNumbering) {
  const std::string base = y_csv();
  // Line 21 is the first row of branch 1 (rows 3..20 are branch 0's 18 points).
  ASSERT_EQ(line_of(base, 21).rfind("1,0,", 0), 0u);
  std::string row = line_of(base, 21);
  const fs::path p = scratch("numbering.csv");
  put(p, replace_line(base, 21, "2" + row.substr(1)));
  std::string m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": line 21: branch:");

  put(p, replace_line(base, 5, "0,3" + line_of(base, 5).substr(3)));
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": line 5: index:");

  put(p, replace_line(base, 3, "1" + line_of(base, 3).substr(1)));
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": line 3: branch:");

  put(p, replace_line(base, 4, "-1" + line_of(base, 4).substr(1)));
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": line 4: branch:");
}

TEST(CentrelineIoMalformed, CsvFieldCountFrameAndShortBranch) {
  const std::string base = y_csv();
  const fs::path p = scratch("fields.csv");
  put(p, replace_line(base, 9, "0,6,1,2,3"));
  std::string m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": line 9:");
  EXPECT_MESSAGE_HAS(m, "5 fields");

  put(p, replace_line(base, 1, "# frame: XYZ"));
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": line 1: frame:");

  put(p, replace_line(base, 1, "# frame: LPS, units: cm"));
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": line 1: units:");

  put(p, "branch,index,x_mm,y_mm,z_mm,radius_mm\n0,0,1,2,3,1\n0,1,1,2,4,1\n1,0,1,2,4,1\n");
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": branch 1:");

  put(p, "branch,index,x_mm,y_mm,z_mm,radius_mm\n0,0,1,2,3,1\n0,1,1,2,nan,1\n");
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": line 3: z_mm: not a finite number");

  put(p, "branch,index,x_mm,y_mm,z_mm,radius_mm\n0,0,1,2,3,1\n0,1,1,2,4,-1\n");
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": line 3: radius_mm: negative");

  put(p, "# only a comment\n");
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": header:");
}

TEST(CentrelineIoMalformed, JsonMissingFieldsAndWrongTypes) {
  const fs::path good = scratch("good.json");
  write_centreline(good, y_graph());
  const auto base = nlohmann::json::parse(slurp(good));
  const fs::path p = scratch("bad.json");
  auto check = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& expected) {
    auto j = base;
    edit(j);
    put(p, j.dump());
    const std::string m = message_of([&] { read_centreline(p); });
    EXPECT_MESSAGE_HAS(m, p.string() + ": " + expected);
  };
  check([](auto& j) { j.erase("frame"); }, "frame: missing");
  check([](auto& j) { j["frame"] = "XYZ"; }, "frame:");
  check([](auto& j) { j["format"] = "something-else"; }, "format:");
  check([](auto& j) { j["version"] = "1"; }, "version: expected an integer");
  check([](auto& j) { j["version"] = 2; }, "version: unsupported");
  check([](auto& j) { j["units"] = "cm"; }, "units:");
  check([](auto& j) { j["nodes"] = 3; }, "nodes: expected an array");
  check([](auto& j) { j["nodes"][2].erase("kind"); }, "nodes[2].kind: missing");
  check([](auto& j) { j["nodes"][2]["kind"] = "leaf"; }, "nodes[2].kind:");
  check([](auto& j) { j["nodes"][1]["id"] = 7; }, "nodes[1].id:");
  check([](auto& j) { j["nodes"][3]["position"] = {1, 2}; }, "nodes[3].position: expected 3 numbers");
  check([](auto& j) { j["branches"][1].erase("start_node"); }, "branches[1].start_node: missing");
  check([](auto& j) { j["branches"][1]["end_node"] = 9; }, "branches[1].end_node: 9 out of range");
  check([](auto& j) { j["branches"][0]["start_node"] = 0.5; }, "branches[0].start_node: expected an integer");
  check([](auto& j) { j["branches"][2]["points"][5].erase(7); }, "branches[2].points[5]: expected 8 numbers");
  check([](auto& j) { j["branches"][2]["points"][5][3] = "r"; }, "branches[2].points[5]: expected 8 numbers");
  check([](auto& j) { j["branches"][2]["points"][1][3] = -2.0; }, "branches[2].points[1].radius_mm: negative");
  check([](auto& j) { j["branches"][0]["points"] = nlohmann::json::array({j["branches"][0]["points"][0]}); },
        "branches[0].points: 1 points");
  check([](auto& j) { j = nlohmann::json::array(); }, "JSON: expected an object");

  put(p, "{\"format\": \"endoproto-centreline\", \"version\": 1,");
  EXPECT_MESSAGE_HAS(message_of([&] { read_centreline(p); }), p.string() + ": JSON: not valid JSON");
  put(p, std::string(100000, '[') + std::string(100000, ']'));
  EXPECT_MESSAGE_HAS(message_of([&] { read_centreline(p); }), p.string() + ": JSON: nested deeper");
}

TEST(CentrelineIoMalformed, VtpLinesIndexingBeyondPoints) {
  // Hand-written ascii VTK file: 3 points, one line cell referencing point 5.
  const fs::path p = scratch("beyond.vtp");
  put(p,
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      " <PolyData>\n"
      "  <Piece NumberOfPoints=\"3\" NumberOfVerts=\"0\" NumberOfLines=\"1\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
      "   <Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 0 0 2 0 0</DataArray></Points>\n"
      "   <Lines>\n"
      "    <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">0 1 5</DataArray>\n"
      "    <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">3</DataArray>\n"
      "   </Lines>\n"
      "  </Piece>\n"
      " </PolyData>\n"
      "</VTKFile>\n");
  const std::string m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string());
  EXPECT_MESSAGE_HAS(m, "connectivity");
}

TEST(CentrelineIoMalformed, VtpArraysAndGraph) {
  vtk::PolyData pd;
  for (int i = 0; i < 4; ++i) pd.points.push_back(Vector3d(i, 0, 0));
  pd.lines = {{0, 1}, {1, 2, 3}};
  const fs::path p = scratch("arrays.vtp");

  // A radius per point, but as 3-vectors.
  pd.point_data["MaximumInscribedSphereRadius"] = {3, std::vector<double>(12, 1.0), "Float64"};
  vtk::write_vtp(p, pd);
  std::string m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": MaximumInscribedSphereRadius:");

  pd.point_data["MaximumInscribedSphereRadius"] = {1, {1, 2, 3, 4}, "Float64"};
  pd.cell_data["BranchStartNode"].values = {0, 1};
  pd.cell_data["BranchEndNode"].values = {1, 5};
  pd.field_data["NodeKinds"].values = {0, 1, 2};
  pd.field_data["NodePositions"] = {3, {0, 0, 0, 1, 0, 0, 3, 0, 0}, "Float64"};
  vtk::write_vtp(p, pd);
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": BranchEndNode[1]:");

  pd.cell_data["BranchEndNode"].values = {1, 2};
  pd.field_data["NodeKinds"].values = {0, 1, 7};
  vtk::write_vtp(p, pd);
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": NodeKinds[2]:");

  pd.field_data["NodeKinds"].values = {0, 1, 2};
  pd.field_strings["SPACE"] = {"XYZ"};
  vtk::write_vtp(p, pd);
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": SPACE:");

  pd.field_strings["SPACE"] = {"RAS"};
  vtk::write_vtp(p, pd);
  const Centreline c = read_centreline(p);  // the graph as stored
  EXPECT_EQ(c.branches[1].start_node, 1);
  EXPECT_EQ(c.nodes[2].kind, NodeKind::End);
  EXPECT_EQ(c.nodes[2].position_mm, Vector3d(-3, 0, 0));

  vtk::PolyData mesh;
  mesh.points = {Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0, 1, 0)};
  mesh.polys = {{0, 1, 2}};
  vtk::write_vtp(p, mesh);
  m = message_of([&] { read_centreline(p); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": Lines: no line cells");
}

TEST(CentrelineIoMalformed, LimitsAreCheckedForEveryEncoding) {
  const Centreline c = y_graph();  // 18 + 12 + 14 = 44 points
  CentrelineReadOptions small;
  small.limits.max_elements = 20;
  for (const auto* name : {"limits.vtp", "limits.json", "limits.csv", "limits.mrk.json"}) {
    SCOPED_TRACE(name);
    const fs::path p = scratch(name);
    write_centreline(p, c);
    const std::string m = message_of([&] { read_centreline(p, small); });
    EXPECT_MESSAGE_HAS(m, p.string());
    EXPECT_MESSAGE_HAS(m, "limit");
  }
}

TEST(CentrelineIoMalformed, UnknownExtensionAndInvalidCentrelineAreRefused) {
  const Centreline good = y_graph();
  EXPECT_MESSAGE_HAS(message_of([&] { write_centreline(scratch("a.txt"), good); }), "a.txt: extension:");
  EXPECT_MESSAGE_HAS(message_of([&] { read_centreline(scratch("a.txt")); }), "a.txt: extension:");
  EXPECT_TRUE(is_centreline_path("x/y.MRK.JSON"));
  EXPECT_TRUE(is_centreline_path("y.csv"));
  EXPECT_FALSE(is_centreline_path("y.stl"));

  // Writing garbage fails before anything is written and keeps the previous file.
  const fs::path p = scratch("kept.json");
  write_centreline(p, good);
  const std::string before = slurp(p);
  Centreline bad = good;
  bad.branches[1].points[4].radius_mm = -1.0;
  const std::string m = message_of([&] { write_centreline(p, bad); });
  EXPECT_MESSAGE_HAS(m, p.string() + ": branches[1].points[4].radius_mm");
  EXPECT_EQ(slurp(p), before);
  EXPECT_MESSAGE_HAS(message_of([&] { write_centreline(p, Centreline{}); }), p.string() + ": branches:");
}

TEST(CentrelineIoMalformed, MarkupsWithoutCurvesOrWithBadPoints) {
  const fs::path p = scratch("bad.mrk.json");
  put(p, R"({"@schema": "x", "markups": [{"type": "Fiducial", "controlPoints": []}]})");
  EXPECT_MESSAGE_HAS(message_of([&] { read_centreline(p); }), p.string() + ": markups: no Curve");
  put(p, R"({"markups": [{"type": "Curve", "controlPoints": [{"position": [1, 2, 3]}, {"position": [1, 2]}]}]})");
  EXPECT_MESSAGE_HAS(message_of([&] { read_centreline(p); }), p.string() + ": markups[0].controlPoints[1].position");
  put(p, R"({"markups": [{"type": "Curve", "coordinateSystem": "XYZ", "controlPoints": []}]})");
  EXPECT_MESSAGE_HAS(message_of([&] { read_centreline(p); }), p.string() + ": markups[0].coordinateSystem");
}

TEST(CentrelineIoMalformed, MutatedFilesFailCleanly) {
  // Seeded byte mutations of valid files: every read either succeeds with a valid centreline or
  // throws FormatError; anything else (another exception, a crash) fails the test.
  const Centreline c = y_graph();
  std::mt19937 rng(12345);
  for (const auto* name : {"fuzz.csv", "fuzz.json", "fuzz.mrk.json", "fuzz.vtp"}) {
    SCOPED_TRACE(name);
    const fs::path p = scratch(name);
    write_centreline(p, c);
    const std::string original = slurp(p);
    int failed_cleanly = 0;
    for (int trial = 0; trial < 300; ++trial) {
      std::string bytes = original;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits; ++e) {
        const std::size_t at = rng() % bytes.size();
        switch (rng() % 3) {
          case 0: bytes[at] = static_cast<char>(rng() % 256); break;
          case 1: bytes.erase(at, 1 + rng() % 16); break;
          default: bytes.insert(at, 1, "0123456789,-.e[]{}\"\n"[rng() % 20]); break;
        }
      }
      const fs::path q = scratch(std::to_string(trial) + "-" + name);
      put_fast(q, bytes);
      try {
        validate_centreline(read_centreline(q), "re-read");
      } catch (const FormatError& e) {
        ++failed_cleanly;
        EXPECT_NE(std::string(e.what()).find(q.string()), std::string::npos) << e.what();
      }
      fs::remove(q);
    }
    EXPECT_GT(failed_cleanly, 0);
  }
}
