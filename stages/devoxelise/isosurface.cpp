#include "stages/devoxelise/isosurface.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>

namespace endoproto {

namespace {

// Cube corner c has offset (c & 1, (c >> 1) & 1, (c >> 2) & 1). Edge e = 4 * axis + combo runs
// along `axis` from corner edge_corner0(e); bit 0 of combo is the offset along axis u = axis+1,
// bit 1 along v = axis+2 (mod 3).
int edge_corner0(int e) {
  const int axis = e / 4, combo = e % 4;
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  return ((combo & 1) << u) | (((combo >> 1) & 1) << v);
}

int edge_between(int c0, int c1) {
  const int diff = c0 ^ c1;
  const int axis = diff == 1 ? 0 : (diff == 2 ? 1 : 2);
  const int base = c0 & c1;
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  return 4 * axis + ((base >> u) & 1) + 2 * ((base >> v) & 1);
}

// The two faces (2 * axis + side) that contain edge e, as a bit mask.
int edge_face_mask(int e) {
  const int axis = e / 4, c0 = edge_corner0(e);
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  return (1 << (2 * u + ((c0 >> u) & 1))) | (1 << (2 * v + ((c0 >> v) & 1)));
}

struct CellCase {
  std::uint8_t n_tris = 0;
  std::uint8_t tri[12][3]{};  // cube edges 0..11
};

struct CaseTable {
  CellCase cases[256];
  CaseTable() {
    for (int c = 0; c < 256; ++c) build(c);
  }

  void build(int config) {
    auto inside = [config](int corner) { return ((config >> corner) & 1) != 0; };
    CellCase& cc = cases[config];
    int next[12];
    std::fill(next, next + 12, -1);
    // Face segments, walking each face counter-clockwise about its outward normal: a segment runs
    // from the crossing where the walk enters the inside to the one where it leaves it, which
    // orients every loop counter-clockwise seen from outside the lumen.
    for (int axis = 0; axis < 3; ++axis)
      for (int side = 0; side < 2; ++side) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        static const int ccw[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
        int q[4];
        for (int n = 0; n < 4; ++n) {
          const int m = side == 1 ? n : (4 - n) % 4;  // reversed order for the -axis face
          q[n] = (side << axis) | (ccw[m][0] << u) | (ccw[m][1] << v);
        }
        bool in[4];
        int count = 0;
        for (int n = 0; n < 4; ++n) count += (in[n] = inside(q[n]));
        if (count == 0 || count == 4) continue;
        int E[4];
        for (int n = 0; n < 4; ++n) E[n] = edge_between(q[n], q[(n + 1) % 4]);
        const bool ambiguous = in[0] == in[2] && in[1] == in[3] && in[0] != in[1];
        if (ambiguous) {
          // Inside corners joined: each outside corner q[n] is cut off by the segment from E[n]
          // (entry) to E[n-1] (exit).
          for (int n = 0; n < 4; ++n)
            if (!in[n]) next[E[n]] = E[(n + 3) % 4];
        } else {
          int entry = -1, exit = -1;
          for (int n = 0; n < 4; ++n) {
            if (!in[n] && in[(n + 1) % 4]) entry = E[n];
            if (in[n] && !in[(n + 1) % 4]) exit = E[n];
          }
          next[entry] = exit;
        }
      }

    // Loops.
    std::vector<std::vector<int>> loops;
    bool used[12] = {};
    for (int e = 0; e < 12; ++e) {
      if (next[e] < 0 || used[e]) continue;
      std::vector<int> loop;
      for (int x = e; !used[x]; x = next[x]) {
        used[x] = true;
        loop.push_back(x);
        if (next[x] < 0) throw std::logic_error("isosurface table: open loop");
      }
      loops.push_back(loop);
    }

    auto add_tri = [&cc](int a, int b, int c) {
      cc.tri[cc.n_tris][0] = static_cast<std::uint8_t>(a);
      cc.tri[cc.n_tris][1] = static_cast<std::uint8_t>(b);
      cc.tri[cc.n_tris][2] = static_cast<std::uint8_t>(c);
      ++cc.n_tris;
    };

    // Two body-diagonal inside corners and nothing else: a tunnel joins their loops. The six
    // other corners form a ring whose members alternate in touching one or the other inside
    // corner; its zig-zag of edge vertices gives six triangles, each holding one loop edge,
    // oriented the way that loop runs.
    int inside_count = 0;
    for (int c = 0; c < 8; ++c) inside_count += inside(c);
    int diag_a = -1;
    if (inside_count == 2)
      for (int c = 0; c < 8; ++c)
        if (inside(c) && inside(c ^ 7)) diag_a = c;
    if (diag_a >= 0) {
      const int a = diag_a, b = diag_a ^ 7;
      int ring[6];
      // Walk the ring through cube edges from a neighbour of a, never stepping back.
      int prev = a, cur = a ^ 1;
      for (int n = 0; n < 6; ++n) {
        ring[n] = cur;
        for (int bit = 0; bit < 3; ++bit) {
          const int nb = cur ^ (1 << bit);
          if (nb != a && nb != b && nb != prev) {
            prev = cur;
            cur = nb;
            break;
          }
        }
      }
      int zig[6];
      for (int n = 0; n < 6; ++n) {
        const int r = ring[n];
        zig[n] = __builtin_popcount(static_cast<unsigned>(r ^ a)) == 1 ? edge_between(r, a) : edge_between(r, b);
      }
      for (int n = 0; n < 6; ++n) {
        const int p = zig[n], mid = zig[(n + 1) % 6], q2 = zig[(n + 2) % 6];
        if (next[p] == q2)
          add_tri(p, q2, mid);
        else
          add_tri(q2, p, mid);
      }
      return;
    }

    for (const auto& loop : loops) {
      const int m = static_cast<int>(loop.size());
      if (m == 3) {
        add_tri(loop[0], loop[1], loop[2]);
        continue;
      }
      int fan = -1;
      for (int s = 0; s < m && fan < 0; ++s) {
        bool ok = true;
        for (int j = 0; j < m && ok; ++j) {
          if (j == s || j == (s + 1) % m || j == (s + m - 1) % m) continue;
          if (edge_face_mask(loop[s]) & edge_face_mask(loop[j])) ok = false;
        }
        if (ok) fan = s;
      }
      // Under the (26, 6) face rule every loop has a safe fan (all 256 configurations are
      // checked by the tests); a loop without one would need an extra vertex.
      if (fan < 0) throw std::logic_error("isosurface table: a loop without a safe fan");
      for (int j = 1; j + 1 < m; ++j) add_tri(loop[fan], loop[(fan + j) % m], loop[(fan + j + 1) % m]);
    }
  }
};

const CaseTable& case_table() {
  static const CaseTable table;
  return table;
}

// Bit n of a 4-bit column code (rows y + 2 z of a cell row) moved to bit 2 n: with the next
// column shifted by one, two codes make the cell's 8-bit corner configuration.
constexpr std::uint8_t kSpread[16] = {0x00, 0x01, 0x04, 0x05, 0x10, 0x11, 0x14, 0x15,
                                      0x40, 0x41, 0x44, 0x45, 0x50, 0x51, 0x54, 0x55};

constexpr double kEdgeClamp = 1e-3;

// Set bits of 0..7, the owned-edge flags (a table: without -mpopcnt the builtin is a call).
constexpr std::int8_t kBits3[8] = {0, 1, 1, 2, 1, 2, 2, 3};

std::uint64_t load8(const std::uint8_t* p) {
  std::uint64_t w;
  std::memcpy(&w, p, sizeof w);
  return w;
}

// Most of a row's span lies wholly inside or wholly outside the lumen. Eight points at a time:
// true when points i..i+7 own no crossing edge (each equals its +x neighbour and, where those
// rows exist, its +y and +z neighbours). Needs i + 9 <= row length.
bool no_owned_edges8(const std::uint8_t* m, const std::uint8_t* my, const std::uint8_t* mz, std::int64_t i) {
  const std::uint64_t x = load8(m + i);
  std::uint64_t diff = x ^ load8(m + i + 1);
  if (my) diff |= x ^ load8(my + i);
  if (mz) diff |= x ^ load8(mz + i);
  return diff == 0;
}

// True when cells i..i+7 of the four point rows are all inside or all outside (columns i..i+8
// equal in every row and across rows). Needs i + 9 <= row length.
bool trivial_cells8(const std::uint8_t* c00, const std::uint8_t* c10, const std::uint8_t* c01,
                    const std::uint8_t* c11, std::int64_t i) {
  const std::uint64_t a = load8(c00 + i), a1 = load8(c00 + i + 1);
  return ((a ^ a1) | (a ^ load8(c10 + i)) | (a ^ load8(c01 + i)) | (a ^ load8(c11 + i)) | (a1 ^ load8(c10 + i + 1)) |
          (a1 ^ load8(c01 + i + 1)) | (a1 ^ load8(c11 + i + 1))) == 0;
}

struct Extractor {
  const std::vector<float>& phi;
  const ImageGeometry& g;
  const PaddedMask& pm;
  std::int64_t P0, P1, P2;
  std::vector<std::int32_t> lo, hi;  // per padded point row: first/last inside i, lo > hi if none
  Eigen::Matrix3d A;                 // world from index, linear part
  bool flip = false;

  Extractor(const std::vector<float>& phi_, const ImageGeometry& g_, const PaddedMask& pm_)
      : phi(phi_), g(g_), pm(pm_), P0(pm_.size[0]), P1(pm_.size[1]), P2(pm_.size[2]) {
    A = g.world_from_index_linear();
    flip = g.direction.determinant() < 0.0;
  }

  std::int64_t row(std::int64_t pj, std::int64_t pk) const { return pj + P1 * pk; }
  const std::uint8_t* row_ptr(std::int64_t r) const { return pm.inside.data() + r * P0; }

  // Range of owned edges of point row (pj, pk): [first, last], or first > last.
  void owned_range(std::int64_t pj, std::int64_t pk, std::int64_t& first, std::int64_t& last) const {
    std::int64_t l = P0, h = -1;
    auto take = [&](std::int64_t r) {
      l = std::min<std::int64_t>(l, lo[static_cast<size_t>(r)]);
      h = std::max<std::int64_t>(h, hi[static_cast<size_t>(r)]);
    };
    take(row(pj, pk));
    if (pj + 1 < P1) take(row(pj + 1, pk));
    if (pk + 1 < P2) take(row(pj, pk + 1));
    if (h < 0) {
      first = 1;
      last = 0;
      return;
    }
    first = std::max<std::int64_t>(0, l - 1);
    last = std::min<std::int64_t>(P0 - 1, h);
  }

  void cell_range(std::int64_t cj, std::int64_t ck, std::int64_t& first, std::int64_t& last) const {
    std::int64_t l = P0, h = -1;
    for (int d = 0; d < 4; ++d) {
      const std::int64_t r = row(cj + (d & 1), ck + (d >> 1));
      l = std::min<std::int64_t>(l, lo[static_cast<size_t>(r)]);
      h = std::max<std::int64_t>(h, hi[static_cast<size_t>(r)]);
    }
    if (h < 0) {
      first = 1;
      last = 0;
      return;
    }
    first = std::max<std::int64_t>(0, l - 1);
    last = std::min<std::int64_t>(P0 - 2, h);
  }

  // Crossing flags (bit axis) of the edges owned by point (pi, pj, pk).
  int owned_edges(std::int64_t pi, const std::uint8_t* r, const std::uint8_t* ry, const std::uint8_t* rz) const {
    const std::uint8_t m = r[pi];
    int f = 0;
    if (pi + 1 < P0 && r[pi + 1] != m) f |= 1;
    if (ry && ry[pi] != m) f |= 2;
    if (rz && rz[pi] != m) f |= 4;
    return f;
  }

  float phi_at(std::int64_t pi, std::int64_t pj, std::int64_t pk) const {
    std::int64_t i = pi - 1, j = pj - 1, k = pk - 1;
    const bool pad = i < 0 || j < 0 || k < 0 || i >= g.size[0] || j >= g.size[1] || k >= g.size[2];
    i = std::clamp<std::int64_t>(i, 0, g.size[0] - 1);
    j = std::clamp<std::int64_t>(j, 0, g.size[1] - 1);
    k = std::clamp<std::int64_t>(k, 0, g.size[2] - 1);
    const float v = phi[static_cast<size_t>(g.linear_index(i, j, k))];
    return pad ? std::fabs(v) : v;
  }

  Eigen::Vector3d edge_vertex(std::int64_t pi, std::int64_t pj, std::int64_t pk, int axis) const {
    std::int64_t q[3] = {pi, pj, pk};
    std::int64_t b[3] = {pi, pj, pk};
    b[axis] += 1;
    const bool a_in = pm.inside[static_cast<size_t>(pm.index(q[0], q[1], q[2]))] != 0;
    const std::int64_t* in = a_in ? q : b;
    const std::int64_t* out = a_in ? b : q;
    const double fin = phi_at(in[0], in[1], in[2]);
    const double fout = phi_at(out[0], out[1], out[2]);
    double t = 0.5;
    if (fin < 0.0 && fout >= 0.0) t = fin / (fin - fout);
    t = std::clamp(t, kEdgeClamp, 1.0 - kEdgeClamp);
    Eigen::Vector3d u(static_cast<double>(in[0] - 1), static_cast<double>(in[1] - 1), static_cast<double>(in[2] - 1));
    const double dir = out[axis] > in[axis] ? 1.0 : -1.0;
    u[axis] += dir * t;
    return g.origin_mm + A * u;
  }
};

// Vertex ids of the x/y/z edges of every point of a padded k layer. Left uninitialised: only
// the crossing edges' entries are written and read, so only the pages near the wall are touched.
struct Layer {
  std::unique_ptr<std::int32_t[]> id[3];
  explicit Layer(std::int64_t n) {
    for (auto& v : id) v.reset(new std::int32_t[static_cast<size_t>(n)]);
  }
};

}  // namespace

SurfaceMesh extract_isosurface(const std::vector<float>& phi, const ImageGeometry& g, const PaddedMask& pm,
                               int threads, IsosurfaceStats* stats, const ProgressFn& progress) {
  threads = resolve_threads(threads);
  const CaseTable& table = case_table();
  Extractor X(phi, g, pm);
  const std::int64_t P0 = X.P0, P1 = X.P1, P2 = X.P2;
  const std::int64_t rows = P1 * P2;
  const std::int64_t cell_rows = (P1 - 1) * (P2 - 1);
  auto report = [&](double f) {
    if (progress) progress("isosurface", f);
  };

  // Pass 1: inside range of every point row.
  X.lo.assign(static_cast<size_t>(rows), static_cast<std::int32_t>(P0));
  X.hi.assign(static_cast<size_t>(rows), -1);
  parallel_for(rows, 1024, threads, [&](std::int64_t b, std::int64_t e) {
    for (std::int64_t r = b; r < e; ++r) {
      const std::uint8_t* m = X.row_ptr(r);
      // memchr/memrchr scan many bytes per cycle; most rows of a scan miss the lumen entirely.
      const void* f = std::memchr(m, 1, static_cast<size_t>(P0));
      if (!f) continue;
      const std::int64_t l = static_cast<const std::uint8_t*>(f) - m;
      const std::int64_t h = static_cast<const std::uint8_t*>(::memrchr(m, 1, static_cast<size_t>(P0))) - m;
      X.lo[static_cast<size_t>(r)] = static_cast<std::int32_t>(l);
      X.hi[static_cast<size_t>(r)] = static_cast<std::int32_t>(h);
    }
  });
  report(0.1);

  // Pass 2: vertices per point row, triangles per cell row.
  std::vector<std::int64_t> vbase(static_cast<size_t>(rows) + 1, 0);
  std::vector<std::int64_t> tbase(static_cast<size_t>(cell_rows) + 1, 0);
  parallel_for(P2, 1, threads, [&](std::int64_t b, std::int64_t e) {
    for (std::int64_t pk = b; pk < e; ++pk)
      for (std::int64_t pj = 0; pj < P1; ++pj) {
        std::int64_t first, last;
        X.owned_range(pj, pk, first, last);
        const std::int64_t r = X.row(pj, pk);
        const std::uint8_t* m = X.row_ptr(r);
        const std::uint8_t* my = pj + 1 < P1 ? X.row_ptr(X.row(pj + 1, pk)) : nullptr;
        const std::uint8_t* mz = pk + 1 < P2 ? X.row_ptr(X.row(pj, pk + 1)) : nullptr;
        std::int64_t nv = 0;
        for (std::int64_t i = first; i <= last;) {
          if (i + 8 <= last + 1 && i + 9 <= P0 && no_owned_edges8(m, my, mz, i)) {
            i += 8;
            continue;
          }
          nv += kBits3[X.owned_edges(i, m, my, mz)];
          ++i;
        }
        vbase[static_cast<size_t>(r) + 1] = nv;
        if (pj + 1 >= P1 || pk + 1 >= P2) continue;
        X.cell_range(pj, pk, first, last);
        if (first > last) continue;
        const std::uint8_t* c00 = m;
        const std::uint8_t* c10 = my;
        const std::uint8_t* c01 = mz;
        const std::uint8_t* c11 = X.row_ptr(X.row(pj + 1, pk + 1));
        std::int64_t nt = 0;
        auto col = [&](std::int64_t i) {
          return static_cast<unsigned>(c00[i] | (c10[i] << 1) | (c01[i] << 2) | (c11[i] << 3));
        };
        unsigned left = col(first);
        for (std::int64_t i = first; i <= last; ++i) {
          if (i + 8 <= last + 1 && i + 9 <= P0 && trivial_cells8(c00, c10, c01, c11, i)) {
            i += 7;
            left = col(i + 1);
            continue;
          }
          const unsigned right = col(i + 1);
          const unsigned config = kSpread[left] | (kSpread[right] << 1);
          left = right;
          if (config == 0 || config == 255) continue;
          nt += table.cases[config].n_tris;
        }
        const std::int64_t cr = pj + (P1 - 1) * pk;
        tbase[static_cast<size_t>(cr) + 1] = nt;
      }
  });
  for (std::int64_t r = 0; r < rows; ++r) vbase[static_cast<size_t>(r) + 1] += vbase[static_cast<size_t>(r)];
  for (std::int64_t c = 0; c < cell_rows; ++c) tbase[static_cast<size_t>(c) + 1] += tbase[static_cast<size_t>(c)];
  const std::int64_t n_edge_vertices = vbase.back();
  const std::int64_t n_faces = tbase.back();
  if (n_edge_vertices > 2147483647 || n_faces > 2147483647)
    throw std::length_error("isosurface: more than 2^31 vertices or faces");
  report(0.3);

  SurfaceMesh mesh;
  mesh.vertices.resize(static_cast<size_t>(n_edge_vertices));
  mesh.faces.resize(static_cast<size_t>(n_faces));
  mesh.face_labels.resize(static_cast<size_t>(n_faces));

  // Per edge of a cell: axis and corner offset.
  int e_axis[12], e_dx[12], e_dy[12], e_dz[12];
  for (int e = 0; e < 12; ++e) {
    const int c0 = edge_corner0(e);
    e_axis[e] = e / 4;
    e_dx[e] = c0 & 1;
    e_dy[e] = (c0 >> 1) & 1;
    e_dz[e] = (c0 >> 2) & 1;
  }

  // Pass 3: vertex positions and faces, over slabs of cell layers.
  const std::int64_t cell_layers = P2 - 1;
  // Few, large slabs: each recomputes the ids of its first point layer and allocates its own.
  const std::int64_t grain = std::max<std::int64_t>(8, (cell_layers + 2 * threads - 1) / (2 * threads));
  parallel_for(
      cell_layers, grain, threads,
      [&](std::int64_t k0, std::int64_t k1) {
        Layer L0(P0 * P1), L1(P0 * P1);
        auto fill_layer = [&](std::int64_t pk, Layer& L, bool write) {
          for (std::int64_t pj = 0; pj < P1; ++pj) {
            std::int64_t first, last;
            X.owned_range(pj, pk, first, last);
            if (first > last) continue;
            const std::int64_t r = X.row(pj, pk);
            const std::uint8_t* m = X.row_ptr(r);
            const std::uint8_t* my = pj + 1 < P1 ? X.row_ptr(X.row(pj + 1, pk)) : nullptr;
            const std::uint8_t* mz = pk + 1 < P2 ? X.row_ptr(X.row(pj, pk + 1)) : nullptr;
            std::int64_t id = vbase[static_cast<size_t>(r)];
            for (std::int64_t i = first; i <= last; ++i) {
              if (i + 8 <= last + 1 && i + 9 <= P0 && no_owned_edges8(m, my, mz, i)) {
                i += 7;
                continue;
              }
              const int f = X.owned_edges(i, m, my, mz);
              if (!f) continue;
              for (int axis = 0; axis < 3; ++axis) {
                if (!(f & (1 << axis))) continue;
                L.id[axis][pj * P0 + i] = static_cast<std::int32_t>(id);
                if (write) mesh.vertices[static_cast<size_t>(id)] = X.edge_vertex(i, pj, pk, axis);
                ++id;
              }
            }
          }
        };
        fill_layer(k0, L0, true);
        for (std::int64_t k = k0; k < k1; ++k) {
          fill_layer(k + 1, L1, k + 1 < k1);
          const Layer* layers[2] = {&L0, &L1};
          for (std::int64_t j = 0; j + 1 < P1; ++j) {
            std::int64_t first, last;
            X.cell_range(j, k, first, last);
            if (first > last) continue;
            const std::uint8_t* c00 = X.row_ptr(X.row(j, k));
            const std::uint8_t* c10 = X.row_ptr(X.row(j + 1, k));
            const std::uint8_t* c01 = X.row_ptr(X.row(j, k + 1));
            const std::uint8_t* c11 = X.row_ptr(X.row(j + 1, k + 1));
            auto col = [&](std::int64_t i) {
              return static_cast<unsigned>(c00[i] | (c10[i] << 1) | (c01[i] << 2) | (c11[i] << 3));
            };
            const std::int64_t cr = j + (P1 - 1) * k;
            std::int64_t tri = tbase[static_cast<size_t>(cr)];
            const bool cap_jk = j == 0 || k == 0 || j == P1 - 2 || k == P2 - 2;
            unsigned left = col(first);
            for (std::int64_t i = first; i <= last; ++i) {
              if (i + 8 <= last + 1 && i + 9 <= P0 && trivial_cells8(c00, c10, c01, c11, i)) {
                i += 7;
                left = col(i + 1);
                continue;
              }
              const unsigned right = col(i + 1);
              const unsigned config = kSpread[left] | (kSpread[right] << 1);
              left = right;
              if (config == 0 || config == 255) continue;
              const CellCase& cc = table.cases[config];
              std::int32_t ids[12];
              for (int t = 0; t < cc.n_tris; ++t)
                for (int c = 0; c < 3; ++c) {
                  const int e = cc.tri[t][c];
                  ids[e] = layers[e_dz[e]]->id[e_axis[e]][(j + e_dy[e]) * P0 + i + e_dx[e]];
                }
              const std::int32_t label = (cap_jk || i == 0 || i == P0 - 2) ? 1 : 0;
              for (int t = 0; t < cc.n_tris; ++t) {
                auto& f = mesh.faces[static_cast<size_t>(tri)];
                f = {ids[cc.tri[t][0]], ids[cc.tri[t][1]], ids[cc.tri[t][2]]};
                if (X.flip) std::swap(f[1], f[2]);
                mesh.face_labels[static_cast<size_t>(tri)] = label;
                ++tri;
              }
            }
          }
          std::swap(L0, L1);
        }
      },
      [&](double f) { report(0.3 + 0.7 * f); });

  if (stats) {
    stats->vertices = n_edge_vertices;
    stats->cap_faces = std::count(mesh.face_labels.begin(), mesh.face_labels.end(), 1);
  }
  return mesh;
}

}  // namespace endoproto
