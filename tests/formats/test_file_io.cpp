// Atomic writes, bounded reads and zlib/gzip codecs.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/zlib_codec.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

namespace {
const endoproto::testing::ScratchFolder kScratch("file-io");

fs::path scratch(const std::string& name) { return kScratch.root() / name; }
}  // namespace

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

// Every name in `dir`, sorted: what a run leaves behind.
static std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

static fs::path empty_folder(const std::string& name) {
  const fs::path d = scratch(name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(FileIo, FileSetAppearsOnlyOnCommit) {
  const fs::path d = empty_folder("set-ok");
  AtomicFileSet files;
  files.write(d / "mesh.vtp", [&](const fs::path& tmp) {
    EXPECT_EQ(tmp.parent_path(), d);  // the same folder: the rename is atomic
    EXPECT_EQ(file_extension(tmp), ".vtp") << tmp;  // writers choose the encoding by extension
    write_file_atomic(tmp, "mesh");
  });
  files.write(d / "mask.nii.gz", [](const fs::path& tmp) {
    EXPECT_EQ(file_extension(tmp), ".nii.gz") << tmp;
    write_file_atomic(tmp, "mask");
  });
  EXPECT_FALSE(fs::exists(d / "mesh.vtp"));
  EXPECT_FALSE(fs::exists(d / "mask.nii.gz"));
  files.commit();
  EXPECT_EQ(names_in(d), (std::vector<std::string>{"mask.nii.gz", "mesh.vtp"}));
  EXPECT_EQ(read_file_bytes(d / "mesh.vtp", 100), "mesh");
  EXPECT_EQ(read_file_bytes(d / "mask.nii.gz", 100), "mask");
}

TEST(FileIo, FileSetFailedWriterLeavesNoOutputAndNoTemporary) {
  const fs::path d = empty_folder("set-writer-fails");
  try {
    AtomicFileSet files;
    files.write(d / "mesh.vtp", [](const fs::path& tmp) { write_file_atomic(tmp, "mesh"); });
    files.write(d / "grid.nrrd", [](const fs::path& tmp) {
      write_file_atomic(tmp, "partial");
      fail(tmp.string(), "", "disk full");
    });
    files.commit();
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    // The user gave grid.nrrd: the message names it, not the temporary.
    EXPECT_EQ(std::string(e.what()), (d / "grid.nrrd").string() + ": disk full");
  }
  EXPECT_EQ(names_in(d), std::vector<std::string>{});
}

TEST(FileIo, FileSetFailedRenameRemovesTheOutputsAlreadyRenamed) {
  const fs::path d = empty_folder("set-rename-fails");
  // A folder with content cannot be replaced by a file.
  fs::create_directories(d / "grid.nrrd" / "in-the-way");
  try {
    AtomicFileSet files;
    files.write(d / "mesh.vtp", [](const fs::path& tmp) { write_file_atomic(tmp, "mesh"); });
    files.write(d / "grid.nrrd", [](const fs::path& tmp) { write_file_atomic(tmp, "grid"); });
    files.commit();
    FAIL() << "expected an error";
  } catch (const FormatError& e) {
    EXPECT_EQ(e.where(), (d / "grid.nrrd").string());
    EXPECT_EQ(e.field(), "rename");
  }
  EXPECT_EQ(names_in(d), std::vector<std::string>{"grid.nrrd"});
  EXPECT_EQ(names_in(d / "grid.nrrd"), std::vector<std::string>{"in-the-way"});
}

TEST(FileIo, FileSetWithoutCommitLeavesNothing) {
  const fs::path d = empty_folder("set-abandoned");
  {
    AtomicFileSet files;
    files.write(d / "report.json", [](const fs::path& tmp) { write_file_atomic(tmp, "{}"); });
  }
  EXPECT_EQ(names_in(d), std::vector<std::string>{});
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
