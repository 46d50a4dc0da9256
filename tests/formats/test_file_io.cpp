// Atomic writes, bounded reads and zlib/gzip codecs.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/zlib_codec.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

static fs::path scratch(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("endoproto-test-file-io-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

TEST(FileIo, AtomicWriteReplacesAndLeavesNoTemporary) {
  const fs::path p = scratch("a.bin");
  write_file_atomic(p, "first");
  write_file_atomic(p, "second");
  EXPECT_EQ(read_file_bytes(p, 100), "second");
  for (const auto& e : fs::directory_iterator(p.parent_path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
}

TEST(FileIo, FailedProducerKeepsPreviousContent) {
  const fs::path p = scratch("b.bin");
  write_file_atomic(p, "kept");
  EXPECT_THROW(write_file_atomic_with(p, [](const fs::path& tmp) {
                 write_file_atomic(tmp, "partial");
                 throw std::runtime_error("simulated failure mid-write");
               }),
               std::runtime_error);
  EXPECT_EQ(read_file_bytes(p, 100), "kept");
}

TEST(FileIo, UnwritableFolderNamesTheFile) {
  try {
    write_file_atomic("/proc/endoproto-no-such-dir/x.bin", "x");
    FAIL() << "expected an error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("/proc/endoproto-no-such-dir/x.bin"), std::string::npos);
  }
}

TEST(FileIo, ReadRefusesOversizedAndMissing) {
  const fs::path p = scratch("c.bin");
  write_file_atomic(p, std::string(1000, 'x'));
  EXPECT_THROW(read_file_bytes(p, 999), FormatError);
  EXPECT_THROW(read_file_bytes(scratch("missing.bin"), 10), FormatError);
}

TEST(FileIo, ExtensionKeepsCompoundEndings) {
  EXPECT_EQ(file_extension("x/a.NII.GZ"), ".nii.gz");
  EXPECT_EQ(file_extension("b.mrk.json"), ".mrk.json");
  EXPECT_EQ(file_extension("c.json"), ".json");
  EXPECT_EQ(file_extension("noext"), "");
}

TEST(Zlib, RoundTripBothWrappers) {
  std::mt19937 rng(7);
  std::string raw(300000, '\0');
  for (auto& c : raw) c = static_cast<char>(rng() % 7);  // compressible, not trivial
  for (const std::string& z : {deflate_zlib(raw), deflate_gzip(raw)}) {
    EXPECT_LT(z.size(), raw.size());
    EXPECT_EQ(inflate_bytes(z, static_cast<std::int64_t>(raw.size()), 1 << 30, "t", "data"), raw);
    EXPECT_EQ(inflate_bytes(z, -1, 1 << 30, "t", "data"), raw);
  }
}

TEST(Zlib, TruncatedCorruptAndOversizedStreamsAreErrors) {
  const std::string raw(100000, 'a');
  const std::string z = deflate_zlib(raw);
  EXPECT_THROW(inflate_bytes(z.substr(0, z.size() / 2), -1, 1 << 30, "t", "d"), FormatError);
  std::string bad = z;
  bad[bad.size() / 2] ^= 0x55;
  bad[bad.size() / 2 + 1] ^= 0x55;
  EXPECT_THROW(inflate_bytes(bad, static_cast<std::int64_t>(raw.size()), 1 << 30, "t", "d"), FormatError);
  EXPECT_THROW(inflate_bytes(z, 1000, 1 << 30, "t", "d"), FormatError);   // longer than declared
  EXPECT_THROW(inflate_bytes(z, 200000, 1 << 30, "t", "d"), FormatError); // shorter than declared
  EXPECT_THROW(inflate_bytes(z, -1, 5000, "t", "d"), FormatError);        // over the limit
  // A few bytes declaring a gigabyte: refused before any allocation (a deflate bomb bound).
  EXPECT_THROW(inflate_bytes(z.substr(0, 50), std::int64_t{1} << 30, std::int64_t{1} << 32, "t", "d"),
               FormatError);
  try {
    inflate_bytes("not a stream", -1, 1 << 20, "scan.mha", "ElementData");
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("scan.mha: ElementData:"), std::string::npos) << e.what();
  }
}
