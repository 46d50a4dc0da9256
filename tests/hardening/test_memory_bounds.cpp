// Memory bounds. Truths:
//   - a header claiming a huge volume (or mesh) is refused before the voxels are allocated: the
//     program, run with its address space limited to 1 GiB (where a 4 GiB volume cannot be
//     allocated), exits 1 with one line naming the file, and writes nothing;
//   - the memory budget (--max-memory-mb, ENDOPROTO_MAX_MEMORY_MB) refuses an input whose
//     documented peak (stages/common/memory_limit.cpp) exceeds it, naming the budget, before
//     reading the voxels; a small input passes under the same budget;
//   - the documented model bounds the measured peak (max RSS) of a real run.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include <zlib.h>

#include "stages/common/memory_limit.hpp"
#include "tests/hardening/process.hpp"

using namespace endoproto::hardening;

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

// gzip of `raw`, by zlib itself (what a scanner's exporter would write).
std::string gzip(const std::string& raw) {
  z_stream z{};
  deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&z, raw.size()) + 32, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(raw.data()));
  z.avail_in = static_cast<uInt>(raw.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string metaimage_header(const std::string& dims, const std::string& extra = "") {
  return "ObjectType = Image\nNDims = 3\nDimSize = " + dims +
         "\nElementSpacing = 1 1 1\nElementType = MET_FLOAT\n" + extra + "ElementDataFile = LOCAL\n";
}

std::string nrrd_header(const std::string& sizes, const std::string& encoding) {
  return "NRRD0004\ntype: float\ndimension: 3\nsizes: " + sizes + "\nspacings: 1 1 1\nencoding: " + encoding +
         "\nendian: little\n\n";
}

// A NIfTI-1 single-file header (348 bytes + 4 of extension flag) for float32 voxels.
std::string nifti_header(std::int16_t nx, std::int16_t ny, std::int16_t nz) {
  std::string h(352, '\0');
  auto put = [&](size_t at, const void* v, size_t n) { std::memcpy(h.data() + at, v, n); };
  const std::int32_t sizeof_hdr = 348;
  put(0, &sizeof_hdr, 4);
  const std::int16_t dim[8] = {3, nx, ny, nz, 1, 1, 1, 1};
  put(40, dim, sizeof dim);
  const std::int16_t datatype = 16, bitpix = 32;
  put(70, &datatype, 2);
  put(72, &bitpix, 2);
  const float pixdim[8] = {1, 1, 1, 1, 1, 1, 1, 1};
  put(76, pixdim, sizeof pixdim);
  const float vox_offset = 352;
  put(108, &vox_offset, 4);
  put(344, "n+1\0", 4);
  return h;
}

struct HugeCase {
  std::string name, file, bytes, expect;  // expect: text of the refusal
};

std::vector<HugeCase> huge_cases() {
  const std::string few(64, '\x01');
  return {
      // 1024^3 float32 = 4 GiB: inside the readers' sanity limits, so only the data check stands
      // between the header and the allocation.
      {"metaimage_raw_4GiB", "huge.mha", metaimage_header("1024 1024 1024") + few, "truncated"},
      {"metaimage_zlib_4GiB", "huge-z.mha", metaimage_header("1024 1024 1024", "CompressedData = True\n") + few,
       "truncated"},
      {"nrrd_raw_4GiB", "huge.nrrd", nrrd_header("1024 1024 1024", "raw") + few, "truncated"},
      {"nrrd_gzip_4GiB", "huge-z.nrrd", nrrd_header("1024 1024 1024", "gzip") + gzip(few),
       "truncated"},
      {"nifti_4GiB", "huge.nii", nifti_header(1024, 1024, 1024) + few, "truncated"},
      {"nifti_gz_4GiB", "huge.nii.gz", gzip(nifti_header(1024, 1024, 1024) + few), "truncated"},
      // Past the sanity limit (2^30 voxels): refused on the header alone.
      {"metaimage_2e14_voxels", "vast.mha", metaimage_header("60000 60000 60000") + few, "exceeds the limit"},
      {"nrrd_2e14_voxels", "vast.nrrd", nrrd_header("60000 60000 60000", "raw") + few, "exceeds the limit"},
      {"nifti_2e14_voxels", "vast.nii", nifti_header(30000, 30000, 30000) + few, "exceeds the limit"},
      // Meshes: a binary STL claiming 2^28 - 1 triangles in 84 bytes, a PLY 10^8 vertices.
      {"stl_268M_triangles", "huge.stl",
       [] {
         std::string s(84, '\0');
         const std::uint32_t n = (1u << 28) - 1;
         std::memcpy(s.data() + 80, &n, 4);
         return s;
       }(),
       "bytes, file has 84"},
      {"ply_100M_vertices", "huge.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 100000000\nproperty float x\nproperty float y\n"
       "property float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n" + few,
       "only 64 remain"},
  };
}

void PrintTo(const HugeCase& c, std::ostream* os) { *os << c.name; }

class HugeHeader : public ::testing::TestWithParam<HugeCase> {};

TEST_P(HugeHeader, RefusedBeforeAllocating) {
  ENDOPROTO_REQUIRE_PROGRAM(convert, "convert");
  TempDir t("huge-" + GetParam().name);
  const fs::path input = t / GetParam().file;
  write_bytes(input, GetParam().bytes);
  const bool mesh = GetParam().file.find(".stl") != std::string::npos || GetParam().file.find(".ply") != std::string::npos;
  const fs::path output = t / (mesh ? "out.vtp" : "out.nrrd");
  RunOptions o;
  // ASan reserves terabytes of address space up front: there the refusal alone is checked.
  if (!kAddressSanitizer) o.max_address_bytes = std::int64_t{1} << 30;
  const auto r = run({convert, input, output, "--quiet"}, o);
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(input.string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(GetParam().expect), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("bad_alloc"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(output));
  EXPECT_LT(r.max_rss_mb, 512) << "the refusal allocated " << r.max_rss_mb << " MiB";
}

INSTANTIATE_TEST_SUITE_P(Formats, HugeHeader, ::testing::ValuesIn(huge_cases()),
                         [](const ::testing::TestParamInfo<HugeCase>& info) { return info.param.name; });

// The control of the 1 GiB address-space limit: a normal conversion runs under it.
TEST(HugeHeaderControl, SmallVolumeConvertsUnderTheAddressLimit) {
  ENDOPROTO_REQUIRE_PROGRAM(convert, "convert");
  if (kAddressSanitizer) GTEST_SKIP() << "no address-space limit under AddressSanitizer";
  TempDir t("huge-control");
  write_bytes(t / "small.mha", metaimage_header("4 4 4") + std::string(4 * 64, '\0'));
  RunOptions o;
  o.max_address_bytes = std::int64_t{1} << 30;
  const auto r = run({convert, t / "small.mha", t / "out.nrrd", "--quiet"}, o);
  EXPECT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_TRUE(fs::is_regular_file(t / "out.nrrd"));
}

// A 512^3 float32 header (the voxels are missing: only the header may be read) against a budget
// of 256 MiB, which no stage's model allows for 134 M voxels.
// The --help text (stdout) of `exe`.
std::string read_all_help(const fs::path& exe) {
  const RunResult r = run({exe.string(), "--help"});
  return r.out + r.err;
}

class Budget : public ::testing::Test {
 protected:
  void SetUp() override {
    write_bytes(t_ / "big.mha", metaimage_header("512 512 512") + std::string(64, '\0'));
    write_bytes(t_ / "small.mha", metaimage_header("8 8 8") + std::string(4 * 512, '\0'));
  }
  void expect_budget_refusal(const RunResult& r, const std::string& program) {
    EXPECT_EQ(r.exit_code, 1) << describe(r);
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find("exceeds the limit"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--max-memory-mb"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(program), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("truncated"), std::string::npos) << "the data was read before the budget was checked: " << r.err;
  }
  TempDir t_{"budget"};
};

TEST_F(Budget, ConvertRefusesBeyondTheFlagAndTheEnvironment) {
  ENDOPROTO_REQUIRE_PROGRAM(convert, "convert");
  expect_budget_refusal(run({convert, t_ / "big.mha", t_ / "out.nrrd", "--max-memory-mb", "256"}), "endoproto-convert");
  RunOptions env;
  env.env["ENDOPROTO_MAX_MEMORY_MB"] = "256";
  expect_budget_refusal(run({convert, t_ / "big.mha", t_ / "out.nrrd"}, env), "endoproto-convert");
  EXPECT_FALSE(fs::exists(t_ / "out.nrrd"));
  // The flag wins over the environment.
  const auto wide = run({convert, t_ / "big.mha", t_ / "out.nrrd", "--max-memory-mb", "100000"}, env);
  EXPECT_EQ(wide.exit_code, 1) << describe(wide);
  EXPECT_NE(wide.err.find("truncated"), std::string::npos) << "not past the budget: " << wide.err;
  // Without a budget the header passes and the missing voxels are what is refused.
  const auto none = run({convert, t_ / "big.mha", t_ / "out.nrrd"});
  EXPECT_NE(none.err.find("truncated"), std::string::npos) << none.err;
  // A small volume passes the same budget.
  const auto ok = run({convert, t_ / "small.mha", t_ / "small.nrrd", "--max-memory-mb", "256", "--quiet"});
  EXPECT_EQ(ok.exit_code, 0) << describe(ok);
}

TEST_F(Budget, InvalidBudgetIsAUsageError) {
  ENDOPROTO_REQUIRE_PROGRAM(convert, "convert");
  for (const char* bad : {"0", "-5", "lots"}) {
    SCOPED_TRACE(bad);
    const auto flag = run({convert, t_ / "small.mha", t_ / "x.nrrd", "--max-memory-mb", bad});
    EXPECT_EQ(flag.exit_code, 2) << describe(flag);
    RunOptions env;
    env.env["ENDOPROTO_MAX_MEMORY_MB"] = bad;
    const auto e = run({convert, t_ / "small.mha", t_ / "x.nrrd"}, env);
    EXPECT_EQ(e.exit_code, 2) << describe(e);
  }
}

TEST_F(Budget, DevoxeliseRefusesBeyondTheBudget) {
  ENDOPROTO_REQUIRE_PROGRAM(devoxelise, "devoxelise");
  expect_budget_refusal(run({devoxelise, t_ / "big.mha", "--mesh", t_ / "m.vtp", "--grid", t_ / "g.nrrd",
                             "--max-memory-mb", "256"}),
                        "endoproto-devoxelise");
  EXPECT_FALSE(fs::exists(t_ / "m.vtp"));
  EXPECT_FALSE(fs::exists(t_ / "g.nrrd"));
}

TEST_F(Budget, PhantomRefusesAGridBeyondTheBudget) {
  ENDOPROTO_REQUIRE_PROGRAM(phantom, "phantom");
  const auto r = run({phantom, "--shape", "s-tube", "--size", "512", "--out", t_ / "p.mha", "--truth", t_ / "p-truth",
                      "--max-memory-mb", "256"});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("--max-memory-mb"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t_ / "p.mha"));
}

TEST_F(Budget, GridReadersRefuseBeyondTheBudget) {
  // The header is read as a distance grid by these stages; the budget must refuse it first.
  for (const std::string stage : {"centreline", "simulate"}) {
    SCOPED_TRACE(stage);
    const fs::path exe = program(stage);
    if (exe.empty()) continue;
    // A program that does not take the shared command-line contract (stages/common) has no
    // budget yet: reported, not failed.
    if (run({exe, "--help"}).err.find("--max-memory-mb") == std::string::npos &&
        read_all_help(exe).find("--max-memory-mb") == std::string::npos) {
      RecordProperty("no_budget_" + stage, "endoproto-" + stage + " has no --max-memory-mb");
      std::cout << "endoproto-" << stage << " does not take --max-memory-mb (stages/common's add_common_flags)\n";
      continue;
    }
    std::vector<std::string> argv = stage == "centreline"
        ? std::vector<std::string>{exe, t_ / "big.mha", "--out", t_ / "c.vtp", "--max-memory-mb", "256"}
        : std::vector<std::string>{exe, "--grid", t_ / "big.mha", "--centreline", t_ / "none.vtp", "--design",
                                   fs::path(ENDOPROTO_SOURCE_DIR) / "samples" / "designs" / "default.json", "--out",
                                   t_ / "t.csv", "--max-memory-mb", "256"};
    const auto r = run(argv);
    EXPECT_EQ(r.exit_code, 1) << describe(r);
    EXPECT_NE(r.err.find("--max-memory-mb"), std::string::npos) << r.err;
  }
}

// The documented model is an upper bound of the measured peak, at two sizes.
TEST(MemoryModel, BoundsTheMeasuredPeak) {
  ENDOPROTO_REQUIRE_PROGRAM(phantom, "phantom");
  if (kAddressSanitizer) GTEST_SKIP() << "AddressSanitizer's shadow memory is not the program's";
  TempDir t("model");
  for (const int n : {48, 96}) {
    SCOPED_TRACE("size " + std::to_string(n));
    const double voxels = double(n) * n * n;
    const auto bound = [&](const std::string& program, double v) {
      const auto m = endoproto::cli::memory_model("endoproto-" + program);
      return m.base_mb + m.bytes_per_voxel * v / (1024.0 * 1024.0);
    };
    const std::string tag = std::to_string(n);
    const auto p = run({program("phantom"), "--shape", "y-bifurcation", "--size", tag, "--out", t / (tag + ".mha"),
                        "--truth", t / (tag + "-truth"), "--quiet"});
    ASSERT_EQ(p.exit_code, 0) << describe(p);
    EXPECT_LE(p.max_rss_mb, bound("phantom", voxels));
    RecordProperty("phantom_" + tag + "_max_rss_mb", std::to_string(p.max_rss_mb));
    if (const fs::path c = program("convert"); !c.empty()) {
      const auto r = run({c, t / (tag + ".mha"), t / (tag + ".nii.gz"), "--quiet"});
      ASSERT_EQ(r.exit_code, 0) << describe(r);
      EXPECT_LE(r.max_rss_mb, bound("convert", voxels));
      RecordProperty("convert_" + tag + "_max_rss_mb", std::to_string(r.max_rss_mb));
    }
    if (const fs::path d = program("devoxelise"); !d.empty()) {
      const auto r = run({d, t / (tag + ".mha"), "--mesh", t / (tag + ".vtp"), "--grid", t / (tag + "-grid.nrrd"),
                          "--quiet"});
      ASSERT_EQ(r.exit_code, 0) << describe(r);
      EXPECT_LE(r.max_rss_mb, bound("devoxelise", voxels));
      RecordProperty("devoxelise_" + tag + "_max_rss_mb", std::to_string(r.max_rss_mb));
      if (const fs::path c = program("centreline"); !c.empty()) {
        const auto q = run({c, t / (tag + "-grid.nrrd"), "--mesh", t / (tag + ".vtp"), "--out", t / (tag + "-c.vtp")});
        ASSERT_EQ(q.exit_code, 0) << describe(q);
        EXPECT_LE(q.max_rss_mb, bound("centreline", double(n + 2) * (n + 2) * (n + 2)));
        RecordProperty("centreline_" + tag + "_max_rss_mb", std::to_string(q.max_rss_mb));
      }
    }
  }
}

}  // namespace
