// endoproto-navigate's own pieces without a network: the frame message's header, the rate bound,
// the decimated mesh sent to the page, the embedded page (self-contained: every file it refers to
// is embedded), the head camera's pose from a snapshot and the state message.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>

#include "stages/navigate/frame_message.hpp"
#include "stages/navigate/frame_stream.hpp"
#include "stages/navigate/mesh_message.hpp"
#include "stages/navigate/rate_limit.hpp"
#include "stages/navigate/state_message.hpp"
#include "stages/navigate/web_assets.hpp"

using namespace endoproto;
using namespace endoproto::navigate;

namespace {

// A UV sphere of radius r (mm) about the origin: rings x segments quads split into triangles.
SurfaceMesh sphere(double r, int rings, int segments) {
  SurfaceMesh m;
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const double th = M_PI * i / rings, ph = 2 * M_PI * j / segments;
      m.vertices.emplace_back(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th));
    }
  auto at = [&](int i, int j) { return i * segments + (j % segments); };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      if (i > 0) m.faces.push_back({at(i, j), at(i + 1, j), at(i, j + 1)});
      if (i < rings - 1) m.faces.push_back({at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)});
    }
  return m;
}

}  // namespace

TEST(FrameMessage, HeaderRoundTripsAndPrecedesTheJpeg) {
  FrameHeader h{123456, (std::uint64_t{1} << 53) - 1, 640, 480, 12.345678901234567};
  const std::string m = frame_message(h, "JPEGBYTES");
  ASSERT_EQ(m.size(), kFrameHeaderBytes + 9);
  EXPECT_EQ(m.substr(0, 4), "EPF1");
  EXPECT_EQ(m.substr(kFrameHeaderBytes), "JPEGBYTES");
  const auto r = read_frame_header(m);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->frame, h.frame);
  EXPECT_EQ(r->last_seq, h.last_seq);
  EXPECT_EQ(r->width, 640);
  EXPECT_EQ(r->height, 480);
  EXPECT_EQ(r->sim_time_s, h.sim_time_s);  // exact: the double's bytes are copied
  EXPECT_FALSE(read_frame_header(m.substr(0, kFrameHeaderBytes - 1)));
  EXPECT_FALSE(read_frame_header("XPF1" + m.substr(4)));
}

TEST(RateLimit, AdmitsTheBurstThenTheRate) {
  RateLimit r(100.0, 100.0);
  int admitted = 0;
  for (int i = 0; i < 150; ++i) admitted += r.admit(10.0);
  EXPECT_EQ(admitted, 100);  // the burst, all at one instant
  admitted = 0;
  for (int i = 0; i < 100; ++i) admitted += r.admit(10.5);
  EXPECT_EQ(admitted, 50);  // 0.5 s at 100 per second
  EXPECT_FALSE(r.admit(10.5));
  EXPECT_TRUE(r.admit(10.52));  // 20 ms later: two more tokens (10 ms would be 1 token up to rounding)
}

TEST(MeshMessage, SmallMeshIsSentWhole) {
  const SurfaceMesh m = sphere(10.0, 8, 12);
  const std::string b = mesh_message(m, 1000);
  std::uint32_t nv = 0, nt = 0;
  std::memcpy(&nv, b.data() + 4, 4);
  std::memcpy(&nt, b.data() + 8, 4);
  EXPECT_EQ(b.substr(0, 4), "EPM1");
  EXPECT_EQ(nv, m.vertices.size());
  EXPECT_EQ(nt, m.faces.size());
  ASSERT_EQ(b.size(), 12 + 12u * nv + 12u * nt);
  float x0 = 0;
  std::memcpy(&x0, b.data() + 12 + 8, 4);  // vertex 0's z: the pole
  EXPECT_FLOAT_EQ(x0, 10.0f);
}

TEST(MeshMessage, LargeMeshIsDecimatedAndKeepsItsShape) {
  const SurfaceMesh m = sphere(10.0, 100, 200);  // 39 800 triangles
  const SurfaceMesh d = decimated_mesh(m, 2000);
  EXPECT_LE(d.faces.size(), 2000u);
  EXPECT_GE(d.faces.size(), 200u);  // not collapsed far below the bound
  // Truth: the sphere of radius 10. A cluster's mean lies inside it by at most its cell's
  // sagitta; with about 2000 triangles the cells are ~1 mm, so every vertex within 0.5 mm.
  for (const auto& v : d.vertices) EXPECT_NEAR(v.norm(), 10.0, 0.5);
  for (const auto& f : d.faces) {
    EXPECT_NE(f[0], f[1]);
    EXPECT_NE(f[1], f[2]);
    EXPECT_NE(f[0], f[2]);
    for (int k = 0; k < 3; ++k) EXPECT_LT(static_cast<std::size_t>(f[k]), d.vertices.size());
  }
}

TEST(WebAssets, ThePageIsSelfContained) {
  const WebAsset* index = find_web_asset("/");
  ASSERT_NE(index, nullptr);
  EXPECT_EQ(index->path, "/index.html");
  EXPECT_EQ(index->content_type, "text/html; charset=utf-8");
  EXPECT_EQ(find_web_asset("/missing.js"), nullptr);
  // Every absolute reference of the page and of its modules (src, href, import ... from), and
  // the import map's targets, is an embedded file: nothing is fetched from elsewhere.
  const std::regex ref(R"re((?:src|href)="(/[^"]*)"|from\s*'(/[^']*)'|"three(?:/addons/)?":\s*"(/[^"]*)")re");
  std::set<std::string> wanted;
  for (const WebAsset& a : web_assets()) {
    if (!a.path.ends_with(".html") && !a.path.ends_with(".js")) continue;
    if (a.path.starts_with("/vendor/")) continue;  // three.js: checked below
    const std::string text(a.body);
    for (std::sregex_iterator it(text.begin(), text.end(), ref), end; it != end; ++it)
      for (int g = 1; g <= 3; ++g)
        if ((*it)[g].matched) wanted.insert((*it)[g].str());
  }
  EXPECT_GE(wanted.size(), 6u);
  for (const std::string& w : wanted) {
    if (w.ends_with("/")) continue;  // the import map's addons prefix
    EXPECT_NE(find_web_asset(w), nullptr) << w;
  }
  // three.module.js imports ./three.core.js; OrbitControls imports 'three' (the import map).
  ASSERT_NE(find_web_asset("/vendor/three/three.module.js"), nullptr);
  EXPECT_NE(find_web_asset("/vendor/three/three.module.js")->body.find("from './three.core.js'"), std::string::npos);
  EXPECT_NE(find_web_asset("/vendor/three/three.core.js"), nullptr);
  EXPECT_NE(find_web_asset("/vendor/three/addons/controls/OrbitControls.js"), nullptr);
}

TEST(FrameStream, CameraIsTheHeadPoseShiftedAgainstTheWall) {
  nav::Snapshot s;
  s.head_tip_mm = {1, 2, 3};
  s.head_axes = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  s.wall_offset_mm = {0, 0, 5};
  const render::Camera c = snapshot_camera(s, 90.0);
  EXPECT_NEAR((c.position_mm - Eigen::Vector3d(1, 2, -2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((c.forward - s.head_axes.col(2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((c.up - s.head_axes.col(1)).norm(), 0.0, 1e-12);
}

TEST(StateMessage, LinksAreInTheImagedDuctsFrame) {
  PublishedState p;
  p.snapshot.links.push_back({{0, 0, 10}, {0, 0, 15}, 0.02});
  p.snapshot.head_tip_mm = {0, 0, 15};
  p.snapshot.wall_offset_mm = {0, 0, 4};
  p.snapshot.last_seq = 42;
  p.lag_s = 0.002;
  const nlohmann::json j = nlohmann::json::parse(state_message(p, {7, 2}));
  EXPECT_EQ(j["type"], "state");
  EXPECT_EQ(j["links"][0], nlohmann::json::parse("[0, 0, 6, 0, 0, 11, 0.02]"));
  EXPECT_EQ(j["head"], nlohmann::json::parse("[0, 0, 11]"));
  EXPECT_EQ(j["last_seq"], 42);
  EXPECT_TRUE(j["target_distance_mm"].is_null());
  EXPECT_DOUBLE_EQ(j["lag_ms"].get<double>(), 2.0);
  EXPECT_EQ(j["frames"], 7);
  EXPECT_EQ(j["clients"], 2);
}
