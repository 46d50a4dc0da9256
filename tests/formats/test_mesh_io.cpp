// SurfaceMesh files (formats/mesh_io/mesh_io.hpp): STL, PLY, OBJ, VTP, legacy VTK.
// Truths: the real VMTK surfaces (counts from the data README; topology of a closed and of a
// three-times-opened tube), an analytic icosphere written and read back through every format,
// and hand-made small files whose triangles are known.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/vtk/polydata.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

namespace {

fs::path aorta_dir() { return fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta"; }

bool have_data() {
  if (fs::exists(aorta_dir() / "aorta-surface.vtp")) return true;
  if (std::getenv("CI")) ADD_FAILURE() << "real data missing under CI: " << aorta_dir();
  return false;
}

const endoproto::testing::ScratchFolder kScratch("mesh-io");

fs::path scratch(const std::string& name) { return kScratch.root() / name; }

fs::path write_text(const std::string& name, const std::string& content) {
  const fs::path p = scratch(name);
  write_file_atomic(p, content);
  return p;
}

void expect_error(const fs::path& path, const std::string& field, const std::string& detail = "",
                  const MeshReadOptions& options = {}) {
  try {
    read_mesh(path, options);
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

using Edge = std::pair<std::int32_t, std::int32_t>;

// Directed edge -> number of faces using it in that direction.
std::map<Edge, int> directed_edges(const SurfaceMesh& m) {
  std::map<Edge, int> e;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) ++e[{f[k], f[(k + 1) % 3]}];
  return e;
}

std::map<Edge, int> undirected_edges(const SurfaceMesh& m) {
  std::map<Edge, int> e;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) ++e[std::minmax(f[k], f[(k + 1) % 3])];
  return e;
}

// Number of closed loops formed by the edges used by one face only.
int boundary_loops(const SurfaceMesh& m) {
  std::map<std::int32_t, std::vector<std::int32_t>> next;
  for (const auto& [e, n] : undirected_edges(m))
    if (n == 1) {
      next[e.first].push_back(e.second);
      next[e.second].push_back(e.first);
    }
  for (const auto& [v, ns] : next)
    if (ns.size() != 2) return -1;  // not a set of simple loops
  std::set<std::int32_t> seen;
  int loops = 0;
  for (const auto& [start, ns] : next) {
    if (seen.count(start)) continue;
    ++loops;
    std::vector<std::int32_t> stack{start};
    while (!stack.empty()) {
      const auto v = stack.back();
      stack.pop_back();
      if (!seen.insert(v).second) continue;
      for (auto w : next[v]) stack.push_back(w);
    }
  }
  return loops;
}

// Icosahedron subdivided once, on the unit sphere scaled by 10 mm and shifted: 42 vertices,
// 80 faces counter-clockwise from outside; normals radial; label 1 on faces above z = 0.
SurfaceMesh icosphere() {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<std::int32_t, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                                {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                                {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                                {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  std::map<Edge, std::int32_t> mid;
  auto midpoint = [&](std::int32_t a, std::int32_t b) {
    const Edge key = std::minmax(a, b);
    if (auto it = mid.find(key); it != mid.end()) return it->second;
    v.push_back((v[a] + v[b]).normalized());
    return mid[key] = static_cast<std::int32_t>(v.size() - 1);
  };
  SurfaceMesh m;
  for (const auto& [a, b, c] : f) {
    const auto ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    m.faces.insert(m.faces.end(), {{a, ab, ca}, {b, bc, ab}, {c, ca, bc}, {ab, bc, ca}});
  }
  const Eigen::Vector3d centre(12.5, -40.25, 101.0 / 3.0);
  for (const auto& p : v) {
    m.vertices.push_back(centre + 10.0 * p);
    m.vertex_normals.push_back(p);
  }
  for (const auto& face : m.faces)
    m.face_labels.push_back((m.vertices[face[0]] + m.vertices[face[1]] + m.vertices[face[2]]).z() / 3 > centre.z());
  return m;
}

// Maps each vertex of `b` to the vertex of `a` at the same position (within tol, relative to
// the coordinate's magnitude), then expects the same faces in the same order.
void expect_same_up_to_welding(const SurfaceMesh& a, const SurfaceMesh& b, double rel_tol) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  ASSERT_EQ(a.faces.size(), b.faces.size());
  std::vector<std::int32_t> to_a(b.vertices.size(), -1);
  for (std::size_t i = 0; i < b.vertices.size(); ++i) {
    for (std::size_t j = 0; j < a.vertices.size(); ++j) {
      const double scale = std::max(1.0, a.vertices[j].cwiseAbs().maxCoeff());
      if ((a.vertices[j] - b.vertices[i]).cwiseAbs().maxCoeff() <= rel_tol * scale) {
        to_a[i] = static_cast<std::int32_t>(j);
        break;
      }
    }
    ASSERT_GE(to_a[i], 0) << "vertex " << i << " of the copy has no match";
  }
  for (std::size_t f = 0; f < a.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(a.faces[f][k], to_a[b.faces[f][k]]) << "face " << f;
}

void expect_identical(const SurfaceMesh& a, const SurfaceMesh& b, bool labels, bool normals) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i) ASSERT_EQ(a.vertices[i], b.vertices[i]) << i;
  EXPECT_EQ(a.faces, b.faces);
  if (labels) EXPECT_EQ(a.face_labels, b.face_labels);
  else EXPECT_TRUE(b.face_labels.empty());
  if (normals) {
    ASSERT_EQ(b.vertex_normals.size(), a.vertex_normals.size());
    for (std::size_t i = 0; i < a.vertex_normals.size(); ++i) ASSERT_EQ(a.vertex_normals[i], b.vertex_normals[i]) << i;
  } else {
    EXPECT_TRUE(b.vertex_normals.empty());
  }
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Real data

TEST(MeshIoReal, AortaSurfaceIsAClosedConsistentSphereInLps) {
  if (!have_data()) GTEST_SKIP() << "no " << aorta_dir();
  MeshReadOptions ras;
  ras.file_frame = Frame::RAS;
  const SurfaceMesh m = read_mesh(aorta_dir() / "aorta-surface.vtp", ras);
  ASSERT_EQ(m.vertices.size(), 6468u);
  ASSERT_EQ(m.faces.size(), 12932u);
  // LPS = RAS with x and y negated, exactly.
  const vtk::PolyData raw = vtk::read_vtp(aorta_dir() / "aorta-surface.vtp");
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    ASSERT_EQ(m.vertices[i], Eigen::Vector3d(-raw.points[i].x(), -raw.points[i].y(), raw.points[i].z())) << i;
  const auto undirected = undirected_edges(m);
  for (const auto& [e, n] : undirected) ASSERT_EQ(n, 2) << "edge " << e.first << "-" << e.second;
  for (const auto& [e, n] : directed_edges(m)) ASSERT_EQ(n, 1) << "directed edge " << e.first << "-" << e.second;
  const auto euler = static_cast<long>(m.vertices.size()) - static_cast<long>(undirected.size()) +
                     static_cast<long>(m.faces.size());
  EXPECT_EQ(euler, 2);
  // Normals_ is the designated normals array: kept, unit, flipped like the points.
  ASSERT_EQ(m.vertex_normals.size(), 6468u);
  const vtk::DataArray& n = raw.point_data.at("Normals_");
  for (std::size_t i = 0; i < m.vertex_normals.size(); ++i) {
    ASSERT_NEAR(m.vertex_normals[i].norm(), 1.0, 1e-4);
    ASSERT_EQ(m.vertex_normals[i].x(), -n.values[3 * i]);
  }
}

TEST(MeshIoReal, OpenEndsStlHasThreeBoundaryLoops) {
  if (!have_data()) GTEST_SKIP() << "no " << aorta_dir();
  const SurfaceMesh m = read_mesh(aorta_dir() / "aorta-surface-open-ends.stl");
  ASSERT_EQ(m.faces.size(), 11887u);
  EXPECT_EQ(boundary_loops(m), 3);
  // A sphere with three holes: V - E + F = 2 - 3.
  const auto euler = static_cast<long>(m.vertices.size()) - static_cast<long>(undirected_edges(m).size()) +
                     static_cast<long>(m.faces.size());
  EXPECT_EQ(euler, -1);
  for (const auto& [e, c] : directed_edges(m)) ASSERT_EQ(c, 1);
}

// ------------------------------------------------------------------------------------------------
// Round trips

TEST(MeshIoRoundTrip, IcosphereIsWhatTheTestBelieves) {
  // Guards the round trips: the fixture itself is closed, consistently oriented, outward.
  const SurfaceMesh m = icosphere();
  EXPECT_EQ(m.vertices.size(), 42u);
  EXPECT_EQ(m.faces.size(), 80u);
  for (const auto& [e, n] : directed_edges(m)) EXPECT_EQ(n, 1);
  for (const auto& f : m.faces) {
    const Eigen::Vector3d n = (m.vertices[f[1]] - m.vertices[f[0]]).cross(m.vertices[f[2]] - m.vertices[f[0]]);
    EXPECT_GT(n.dot(m.vertex_normals[f[0]]), 0.0);
  }
  int ones = 0;
  for (auto l : m.face_labels) ones += l;
  EXPECT_GT(ones, 0);
  EXPECT_LT(ones, 80);
}

TEST(MeshIoRoundTrip, ExactFormatsKeepEverythingTheyCanHold) {
  const SurfaceMesh m = icosphere();
  struct Case {
    const char* name;
    bool binary, labels, normals;
  };
  for (const Case& c : {Case{"a.ply", true, true, true}, Case{"b.ply", false, true, true}, Case{"c.vtp", true, true, true},
                        Case{"d.vtp", false, true, true}, Case{"e.obj", false, false, true},
                        Case{"f.vtk", true, true, true}, Case{"g.vtk", false, true, true}}) {
    SCOPED_TRACE(c.name);
    MeshWriteOptions o;
    o.binary = c.binary;
    write_mesh(scratch(c.name), m, o);
    expect_identical(m, read_mesh(scratch(c.name)), c.labels, c.normals);
  }
}

TEST(MeshIoRoundTrip, StlWeldsBackToTheSameMesh) {
  const SurfaceMesh m = icosphere();
  for (bool binary : {true, false}) {
    SCOPED_TRACE(binary);
    MeshWriteOptions o;
    o.binary = binary;
    const fs::path p = scratch(binary ? "b.stl" : "a.stl");
    write_mesh(p, m, o);
    const SurfaceMesh r = read_mesh(p);
    EXPECT_TRUE(r.face_labels.empty());
    EXPECT_TRUE(r.vertex_normals.empty());
    // Binary STL holds float32: relative error below 2^-24 ~ 6e-8, tested at 1e-5. Ascii STL
    // is written with shortest round-trip doubles: exact.
    expect_same_up_to_welding(m, r, binary ? 1e-5 : 0.0);
    if (binary) {
      EXPECT_EQ(fs::file_size(p), 84u + 50u * 80u);
    }
  }
}

TEST(MeshIoRoundTrip, FrameTagsWinOverTheReadOption) {
  const SurfaceMesh m = icosphere();
  for (const char* name : {"t.stl", "t.ply", "t.obj", "t.vtp"}) {
    for (bool binary : {true, false}) {
      SCOPED_TRACE(std::string(name) + (binary ? " binary" : " ascii"));
      const fs::path p = scratch(name);
      MeshWriteOptions ras;
      ras.file_frame = Frame::RAS;
      ras.binary = binary;
      write_mesh(p, m, ras);
      // Read with the default (LPS) option: the RAS tag wins, LPS comes back. The flip is exact,
      // so only STL's float32 rounding remains.
      const SurfaceMesh r = read_mesh(p);
      const bool stl = std::string(name) == "t.stl";
      expect_same_up_to_welding(m, r, stl && binary ? 1e-5 : 0.0);
      // Claiming the file is LPS-less RAS changes nothing either: the tag decides.
      MeshReadOptions claim;
      claim.file_frame = Frame::RAS;
      EXPECT_EQ(read_mesh(p, claim).vertices, r.vertices);
    }
  }
  // The file content is in RAS: the first vertex of the OBJ is (-x, -y, z).
  MeshWriteOptions ras;
  ras.file_frame = Frame::RAS;
  write_mesh(scratch("c.obj"), m, ras);
  const std::string text = read_file_bytes(scratch("c.obj"), 1 << 20);
  EXPECT_NE(text.find("# SPACE=RAS"), std::string::npos);
  const std::size_t v = text.find("\nv ");
  ASSERT_NE(v, std::string::npos);
  std::istringstream first(text.substr(v + 3, 200));
  Eigen::Vector3d written;
  first >> written.x() >> written.y() >> written.z();
  EXPECT_EQ(written, Eigen::Vector3d(-m.vertices[0].x(), -m.vertices[0].y(), m.vertices[0].z()));
  const vtk::PolyData pd = [&] {
    write_mesh(scratch("c.vtp"), m, ras);
    return vtk::read_vtp(scratch("c.vtp"));
  }();
  EXPECT_EQ(pd.field_strings.at("SPACE"), std::vector<std::string>{"RAS"});
  EXPECT_EQ(pd.points[0], Eigen::Vector3d(-m.vertices[0].x(), -m.vertices[0].y(), m.vertices[0].z()));
}

TEST(MeshIoRoundTrip, UntaggedFilesFollowTheReadOption) {
  const fs::path p = write_text("untagged.obj", "v 1 2 3\nv 4 5 6\nv 7 8 10\nf 1 2 3\n");
  EXPECT_EQ(read_mesh(p).vertices[0], Eigen::Vector3d(1, 2, 3));
  MeshReadOptions ras;
  ras.file_frame = Frame::RAS;
  EXPECT_EQ(read_mesh(p, ras).vertices[0], Eigen::Vector3d(-1, -2, 3));
}

// ------------------------------------------------------------------------------------------------
// Hand-made files

TEST(MeshIoParse, PlyPolygonsAreFanTriangulatedWithLabelsAndSkippedProperties) {
  const std::string ply =
      "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nelement vertex 5\r\nproperty float x\r\n"
      "property float y\r\nproperty float z\r\nproperty uchar red\r\nproperty list uchar int extra\r\n"
      "element face 2\r\nproperty int label\r\nproperty list uchar uint vertex_index\r\n"
      "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\nend_header\r\n"
      "0 0 0 255 0\r\n1 0 0 255 2 7 7\r\n1 1 0 0 0\r\n0 1 0 0 1 9\r\n0.5 2 0 0 0\r\n"
      "7 4 0 1 2 3\r\n9 3 3 2 4\r\n0 1\r\n";
  const SurfaceMesh m = read_mesh(write_text("hand.ply", ply));
  ASSERT_EQ(m.vertices.size(), 5u);
  EXPECT_EQ(m.vertices[4], Eigen::Vector3d(0.5, 2, 0));
  const std::vector<std::array<std::int32_t, 3>> faces = {{0, 1, 2}, {0, 2, 3}, {3, 2, 4}};
  EXPECT_EQ(m.faces, faces);
  EXPECT_EQ(m.face_labels, (std::vector<std::int32_t>{7, 7, 9}));
}

TEST(MeshIoParse, PlyBigEndianBinary) {
  // 3 vertices as big-endian doubles, one face "3 0 1 2" with a uchar count and int indices.
  std::string body;
  auto be64 = [&](double v) {
    std::uint64_t u;
    std::memcpy(&u, &v, 8);
    for (int i = 7; i >= 0; --i) body += static_cast<char>((u >> (8 * i)) & 0xFF);
  };
  auto be32 = [&](std::int32_t v) {
    for (int i = 3; i >= 0; --i) body += static_cast<char>((static_cast<std::uint32_t>(v) >> (8 * i)) & 0xFF);
  };
  for (double v : {0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0, 1.0 / 3.0, 0.0}) be64(v);
  body += '\x03';
  for (int i : {0, 1, 2}) be32(i);
  const std::string header =
      "ply\nformat binary_big_endian 1.0\ncomment SPACE=LPS\nelement vertex 3\nproperty double x\nproperty double y\n"
      "property double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  MeshReadOptions ras;
  ras.file_frame = Frame::RAS;  // the comment tag says LPS and wins
  const SurfaceMesh m = read_mesh(write_text("be.ply", header + body), ras);
  ASSERT_EQ(m.vertices.size(), 3u);
  EXPECT_EQ(m.vertices[0], Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(m.vertices[2], Eigen::Vector3d(0.0, 1.0 / 3.0, 0.0));
  EXPECT_EQ(m.faces, (std::vector<std::array<std::int32_t, 3>>{{0, 1, 2}}));
}

TEST(MeshIoParse, ObjCornerFormsNegativeIndicesAndNormals) {
  const std::string obj =
      "# a square and a triangle\nmtllib x.mtl\no square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0\n"
      "vt 0 0\nvn 0 0 1\ng top\nusemtl m\ns off\nf 1/1/1 2/1/1 3/1/1 4/1/1\nv 2 2 2\nf -3//1 -2//1 \\\n -1//1\n"
      "l 1 2\n";
  const SurfaceMesh m = read_mesh(write_text("corners.obj", obj));
  ASSERT_EQ(m.vertices.size(), 5u);
  EXPECT_EQ(m.faces, (std::vector<std::array<std::int32_t, 3>>{{0, 1, 2}, {0, 2, 3}, {2, 3, 4}}));
  // Every corner of every vertex names normal 1: kept as one per vertex.
  ASSERT_EQ(m.vertex_normals.size(), 5u);
  EXPECT_EQ(m.vertex_normals[4], Eigen::Vector3d(0, 0, 1));
  // Vertex 1 with two different normals: not one per vertex, so dropped.
  const SurfaceMesh d = read_mesh(write_text("conflict.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nvn 0 0 -1\n"
                                                              "f 1//1 2//1 3//1\nf 2//2 4//2 3//2\n"));
  EXPECT_EQ(d.faces.size(), 2u);
  EXPECT_TRUE(d.vertex_normals.empty());
}

TEST(MeshIoParse, BinaryStlWhoseHeaderSaysSolid) {
  std::string stl = "solid but actually binary";
  stl.resize(80, ' ');
  const std::uint32_t count = 2;
  stl.append(reinterpret_cast<const char*>(&count), 4);
  auto vec = [&](float x, float y, float z) {
    for (float v : {x, y, z}) stl.append(reinterpret_cast<const char*>(&v), 4);
  };
  vec(0, 0, 1), vec(0, 0, 0), vec(1, 0, 0), vec(0, 1, 0), stl += std::string(2, '\0');
  vec(0, 0, 1), vec(1, 0, 0), vec(1, 1, 0), vec(0, 1, 0), stl += std::string(2, '\0');
  const SurfaceMesh m = read_mesh(write_text("solid-binary.stl", stl));
  ASSERT_EQ(m.vertices.size(), 4u);  // six corners welded into four vertices
  EXPECT_EQ(m.faces, (std::vector<std::array<std::int32_t, 3>>{{0, 1, 2}, {1, 3, 2}}));
  EXPECT_EQ(m.vertices[3], Eigen::Vector3d(1, 1, 0));
}

TEST(MeshIoParse, VtpPolygonsAndStripsBecomeTrianglesWithTheirLabels) {
  vtk::PolyData pd;
  pd.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}};
  pd.lines = {{0, 4}};
  pd.polys = {{0, 1, 2, 3}, {0, 1, 4}};
  pd.cell_data["FaceLabel"] = vtk::DataArray{1, {5, 1, 0}, "Int32"};  // the line's tuple first
  write_vtp(scratch("poly.vtp"), pd);
  const SurfaceMesh m = read_mesh(scratch("poly.vtp"));
  EXPECT_EQ(m.faces, (std::vector<std::array<std::int32_t, 3>>{{0, 1, 2}, {0, 2, 3}, {0, 1, 4}}));
  EXPECT_EQ(m.face_labels, (std::vector<std::int32_t>{1, 1, 0}));
}

// ------------------------------------------------------------------------------------------------
// Malformed input

TEST(MeshIoMalformed, Stl) {
  MeshWriteOptions o;
  write_mesh(scratch("whole.stl"), icosphere(), o);
  const std::string whole = read_file_bytes(scratch("whole.stl"), 1 << 20);
  expect_error(write_text("cut.stl", whole.substr(0, 3000)), "triangle count", "80 triangles need 4084 bytes, file has 3000");
  expect_error(write_text("short.stl", "tiny"), "header", "shorter than the 84-byte");
  expect_error(write_text("ascii-nan.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 zz\n"),
               "facet 0", "line 5: \"zz\" is not a number");
  expect_error(write_text("ascii-word.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                                            "vertex 0 1 0\nendloop\nendfacet\nfacet\n"),
               "facet 1", "expected \"normal\"");
  expect_error(write_text("ascii-two.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                                           "endloop\nendfacet\nendsolid\n"),
               "facet 0", "loop of 2 vertices");
}

TEST(MeshIoMalformed, Ply) {
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                           "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  EXPECT_EQ(read_mesh(write_text("ok.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")).faces.size(), 1u);
  expect_error(write_text("magic.ply", "plx\n" + head.substr(4)), "header", "does not start with \"ply\"");
  expect_error(write_text("format.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n"), "header", "unknown format");
  expect_error(write_text("noend.ply", head.substr(0, head.size() - 11)), "header", "no end_header");
  expect_error(write_text("orphan.ply", "ply\nformat ascii 1.0\nproperty float x\nend_header\n"), "header",
               "line 3: property before any element");
  expect_error(write_text("index.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n"), "face 0",
               "vertex index 5 out of range (3 vertices)");
  expect_error(write_text("early.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n"), "face 0", "file ends early");
  expect_error(write_text("twogon.ply", head + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n"), "face 0", "polygon of 2 vertices");
  std::string big = head;
  big.replace(big.find("vertex 3"), 8, "vertex 1000000");
  expect_error(write_text("count.ply", big + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), "element vertex",
               "1000000 records need at least");
  std::string bin = head;
  bin.replace(bin.find("ascii"), 5, "binary_little_endian");
  expect_error(write_text("bin-count.ply", bin + std::string(20, '\0')), "element vertex", "only 20 remain");
  expect_error(write_text("noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n"),
               "element vertex", "no scalar property y");
}

TEST(MeshIoMalformed, Obj) {
  expect_error(write_text("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"), "face 0", "line 4: vertex index 0");
  expect_error(write_text("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n"), "face 1",
               "vertex index 9 out of range (3 vertices)");
  expect_error(write_text("negative.obj", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\n"), "face 0", "reaches before the first");
  expect_error(write_text("coord.obj", "v 0 0 zero\n"), "v", "line 1: \"zero\" is not a number");
  expect_error(write_text("short.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n"), "face 0", "fewer than 3 corners");
  expect_error(write_text("vn.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n"), "face 0",
               "normal index 2 out of range");
}

TEST(MeshIoMalformed, VtpAndDispatch) {
  vtk::PolyData pd;
  pd.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  pd.polys = {{0, 1}};
  write_vtp(scratch("twogon.vtp"), pd);
  expect_error(scratch("twogon.vtp"), "Polys", "cell 0 has 2 points");
  pd.polys = {{0, 1, 2}};
  pd.field_strings["SPACE"] = {"XYZ"};
  write_vtp(scratch("space.vtp"), pd);
  expect_error(scratch("space.vtp"), "FieldData SPACE", "\"XYZ\"");
  expect_error(write_text("mesh.off", "OFF\n"), "extension", "\".off\"");
  try {
    write_mesh(scratch("out.xyz"), icosphere());
    ADD_FAILURE() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("extension"), std::string::npos);
  }
  SurfaceMesh bad = icosphere();
  bad.faces[3][1] = 42;
  EXPECT_THROW(write_mesh(scratch("bad.ply"), bad), FormatError);
  EXPECT_FALSE(fs::exists(scratch("bad.ply")));
  EXPECT_TRUE(is_mesh_path("a/b.STL"));
  EXPECT_FALSE(is_mesh_path("a/b.mha"));
}

TEST(MeshIoReal, AvfLegacyVtkStripsGiveTheReadmeTriangleCount) {
  const fs::path p = fs::path(ENDOPROTO_SHARED_DATA) / "fnndsc-avf-mr" / "avf.vtk";
  if (!fs::exists(p)) {
    if (std::getenv("CI")) ADD_FAILURE() << "real data missing under CI: " << p;
    GTEST_SKIP();
  }
  MeshReadOptions o;
  o.file_frame = Frame::RAS;
  const SurfaceMesh m = read_mesh(p, o);
  EXPECT_EQ(m.vertices.size(), 4754u);  // POINTS 4754
  EXPECT_EQ(m.faces.size(), 9314u);     // the data README: 9,314 triangles from 1,900 strips
  EXPECT_EQ(m.vertex_normals.size(), 4754u);
  // The first point, -11.192 -33.3454 -9.91477 in RAS, is LPS (11.192, 33.3454, -9.91477).
  EXPECT_NEAR(m.vertices[0].x(), 11.192, 1e-5);
  EXPECT_NEAR(m.vertices[0].y(), 33.3454, 1e-5);
  EXPECT_NEAR(m.vertices[0].z(), -9.91477, 1e-5);
}

TEST(MeshIoParse, LegacyVtkStripsPolygonsCellLabelsAndVersion5Offsets) {
  // Version 3: a quad (fan: 2 triangles), then a strip of 4 points (2 triangles, the second
  // reversed to keep the orientation); cells are numbered verts, lines, polys, strips.
  const std::string v3 =
      "# vtk DataFile Version 3.0\ntitle SPACE=LPS\nASCII\nDATASET POLYDATA\nPOINTS 6 float\n"
      "0 0 0 1 0 0 1 1 0 0 1 0 2 0 0 2 1 0\nVERTICES 1 2\n1 5\nTRIANGLE_STRIPS 1 5\n4 1 4 2 5\n"
      "POLYGONS 1 5\n4 0 1 2 3\nCELL_DATA 3\nSCALARS ModelFaceID int\nLOOKUP_TABLE default\n7 1 2\n"
      "FIELD FieldData 1\nFaceLabel 1 3 int\n0 0 1\nPOINT_DATA 6\nNORMALS Normals float\n"
      "0 0 1 0 0 1 0 0 1 0 0 1 0 0 1 0 0 1\n";
  const SurfaceMesh m = read_mesh(write_text("v3.vtk", v3));
  ASSERT_EQ(m.faces.size(), 4u);
  EXPECT_EQ(m.faces[0], (std::array<std::int32_t, 3>{0, 1, 2}));
  EXPECT_EQ(m.faces[1], (std::array<std::int32_t, 3>{0, 2, 3}));
  EXPECT_EQ(m.faces[2], (std::array<std::int32_t, 3>{1, 4, 2}));
  EXPECT_EQ(m.faces[3], (std::array<std::int32_t, 3>{2, 4, 5}));
  EXPECT_EQ(m.face_groups, (std::vector<std::int32_t>{1, 1, 2, 2}));
  EXPECT_EQ(m.face_labels, (std::vector<std::int32_t>{0, 0, 1, 1}));
  EXPECT_EQ(m.vertex_normals.size(), 6u);
  // Version 5.1 (VTK 9's default): OFFSETS and CONNECTIVITY, METADATA blocks read over.
  const std::string v5 =
      "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n"
      "0 0 0 1 0 0 1 1 0 0 1 0\nMETADATA\nINFORMATION 0\n\nPOLYGONS 3 6\nOFFSETS vtktypeint64\n0 3 6\n"
      "CONNECTIVITY vtktypeint64\n0 1 2 0 2 3\n";
  const SurfaceMesh m5 = read_mesh(write_text("v5.vtk", v5), MeshReadOptions{Frame::RAS});
  ASSERT_EQ(m5.faces.size(), 2u);
  EXPECT_EQ(m5.faces[1], (std::array<std::int32_t, 3>{0, 2, 3}));
  EXPECT_EQ(m5.vertices[1], Eigen::Vector3d(-1, 0, 0));  // untagged, read as RAS
}

TEST(MeshIoMalformed, LegacyVtk) {
  const std::string head = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\n";
  expect_error(write_text("nomagic.vtk", "hello\n"), "header");
  expect_error(write_text("grid.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n"), "DATASET",
               "not POLYDATA");
  expect_error(write_text("format.vtk", "# vtk DataFile Version 3.0\nt\nUTF8\nDATASET POLYDATA\n"), "format");
  // Counts far beyond what the file holds are refused before any allocation.
  expect_error(write_text("huge.vtk", head + "POINTS 200000000 float\n0 0 0\n"), "POINTS", "do not fit");
  expect_error(write_text("hugecells.vtk", head + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 99999999\n3 0 1 2\n"),
               "POLYGONS", "do not fit");
  expect_error(write_text("index.vtk", head + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 7\n"), "POLYGONS",
               "point index 7");
  expect_error(write_text("cellsize.vtk", head + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n5 0 1 2\n"),
               "POLYGONS", "beyond the declared size");
  expect_error(write_text("text.vtk", head + "POINTS 3 float\n0 0 0 1 0 x 0 1 0\n"), "POINTS", "\"x\"");
  expect_error(write_text("keyword.vtk", head + "POINTS 1 float\n0 0 0\nBOGUS 3\n"), "BOGUS", "unknown keyword");
  expect_error(write_text("type.vtk", head + "POINTS 1 quaternion\n0 0 0\n"), "POINTS", "unsupported data type");
  expect_error(write_text("celldata.vtk", head + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 2\n"
                                                "CELL_DATA 2\nSCALARS FaceLabel int\nLOOKUP_TABLE default\n0 1\n"),
               "CELL_DATA", "2 tuples for 1 cells");
  // Binary data cut short.
  std::string bin = "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET POLYDATA\nPOINTS 3 float\n";
  bin += std::string(20, '\0');
  expect_error(write_text("short.vtk", bin), "POINTS", "do not fit");
}

TEST(MeshIoParse, VtpCellEntityIdsBecomeFaceGroups) {
  vtk::PolyData pd;
  pd.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  pd.polys = {{0, 1, 2, 3}, {0, 2, 1}};
  pd.cell_data["CellEntityIds"].values = {1, 2};
  write_vtp(scratch("groups.vtp"), pd);
  const SurfaceMesh m = read_mesh(scratch("groups.vtp"));
  EXPECT_EQ(m.face_groups, (std::vector<std::int32_t>{1, 1, 2}));
  EXPECT_TRUE(m.face_labels.empty());
}
