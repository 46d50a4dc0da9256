// endoproto-convert on a scanner's export folder holding two series (the real files of
// ../shared/data/dicom-samples/: the enhanced CT eCT_Supplemental.dcm, SeriesNumber 3, and the
// enhanced MR emri_small.dcm, SeriesNumber 301, whose geometry was stripped): refused on one
// error line followed by one line per series, exit 1, nothing written; read with --series.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "formats/volume_io/volume_io.hpp"
#include "tests/support/process.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using endoproto::testing::describe;
using endoproto::testing::line_count;
using endoproto::testing::run_built_program;

namespace {

const endoproto::testing::ScratchFolder kScratch("convert-dicom-cli");

fs::path export_folder(const fs::path& root) {
  const fs::path samples = fs::path(ENDOPROTO_SHARED_DATA) / "dicom-samples";
  const fs::path d = root / "export";
  fs::create_directories(d);
  fs::copy_file(samples / "eCT_Supplemental.dcm", d / "IM0001");
  fs::copy_file(samples / "emri_small.dcm", d / "IM0002");
  return d;
}

}  // namespace

TEST(ConvertDicomCli, SeveralSeriesAreListedAndOneIsChosenWithSeries) {
  if (!fs::exists(fs::path(ENDOPROTO_SHARED_DATA) / "dicom-samples" / "eCT_Supplemental.dcm")) {
    if (std::getenv("CI")) FAIL() << "real data missing";
    GTEST_SKIP() << "real data missing";
  }
  const fs::path root = kScratch.test_dir();
  const fs::path d = export_folder(root);
  const fs::path out = root / "ct.nrrd";
  const std::string args = "'" + d.string() + "' '" + out.string() + "'";

  auto r = run_built_program("endoproto-convert", args);
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_EQ(r.err, "endoproto-convert: " + d.string() +
                       ": SeriesInstanceUID: 2 series in one folder; choose one with --series and its "
                       "SeriesInstanceUID, SeriesNumber or SeriesDescription:\n"
                       "  series 3 \"\": 512 x 512 x 2, spacing 0.3887 x 0.3887 x 10 mm, 1 file, UID "
                       "1.3.6.1.4.1.5962.1.3.10.3.1166562673.14401\n"
                       "  series 301 \"\": cannot be placed (IM0002: PerFrameFunctionalGroupsSequence)\n");
  EXPECT_FALSE(fs::exists(out));

  r = run_built_program("endoproto-convert", args + " --series 'Arterial phase'");
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find(": --series: no series is \"Arterial phase\""), std::string::npos) << r.err;
  EXPECT_EQ(line_count(r.err), 3) << r.err;
  EXPECT_FALSE(fs::exists(out));

  r = run_built_program("endoproto-convert", args + " --series 301");
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("IM0002: PerFrameFunctionalGroupsSequence: missing"), std::string::npos) << r.err;
  EXPECT_EQ(line_count(r.err), 1) << r.err;
  EXPECT_FALSE(fs::exists(out));

  for (const char* series : {"3", "1.3.6.1.4.1.5962.1.3.10.3.1166562673.14401"}) {
    r = run_built_program("endoproto-convert", args + " --series " + series);
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Volume v = read_volume(out);
    EXPECT_EQ(v.geometry.size, (std::array<std::int64_t, 3>{512, 512, 2}));
    EXPECT_NEAR(v.geometry.spacing_mm[2], 10.0, 1e-9);
    fs::remove(out);
  }
}
