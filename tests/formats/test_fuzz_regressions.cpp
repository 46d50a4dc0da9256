// Replays the fuzzers' inputs through the same contract check the harnesses run
// (tests/fuzz/fuzz_targets.hpp), in the normal and the sanitizer builds:
//   - every seed of tests/fuzz/corpus/<target>/ is a valid file: its reader accepts it;
//   - every input of tests/fuzz/regressions/<target>/ once broke a reader (crash, sanitizer
//     report, wrong exception, invalid result); it must now give the outcome recorded in
//     tests/fuzz/regressions/expected.tsv: "accepted", or a FormatError naming the file whose
//     message contains the recorded text (the field at fault).
// Truth: the recorded outcomes; the seeds were written by our writers and by VTK, nibabel, GDCM
// and OpenCV (tests/fuzz/make_corpus.*).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/fuzz/fuzz_targets.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

namespace {

const fs::path kFuzzDir = fs::path(ENDOPROTO_SOURCE_DIR) / "tests" / "fuzz";

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file()) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// "target/file" -> expected outcome, from expected.tsv (tab-separated; '#' starts a comment).
std::map<std::string, std::string> expected_outcomes() {
  std::map<std::string, std::string> out;
  std::ifstream in(kFuzzDir / "regressions" / "expected.tsv");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto tab = line.find('\t');
    if (tab == std::string::npos) {
      ADD_FAILURE() << "expected.tsv: line without a tab: " << line;
      continue;
    }
    out[line.substr(0, tab)] = line.substr(tab + 1);
  }
  return out;
}

class FuzzTarget : public ::testing::TestWithParam<std::string> {};

TEST_P(FuzzTarget, EverySeedIsAccepted) {
  const std::vector<fs::path> seeds = files_in(kFuzzDir / "corpus" / GetParam());
  // At least one seed per target, else the fuzzer starts blind (and this test would pass empty).
  ASSERT_FALSE(seeds.empty()) << "no seed in tests/fuzz/corpus/" << GetParam();
  for (const fs::path& seed : seeds) {
    SCOPED_TRACE(seed.string());
    // Seeds stay small so that the corpus costs nothing to keep and the fuzzer mutates fast.
    EXPECT_LE(fs::file_size(seed), 8u * 1024u);
    try {
      const fuzz::Outcome o = fuzz::run_target(GetParam(), file_bytes(seed));
      EXPECT_TRUE(o.accepted) << "seed refused: " << o.error;
    } catch (const fuzz::ContractBroken& e) {
      ADD_FAILURE() << "contract broken: " << e.what();
    }
  }
}

TEST_P(FuzzTarget, EveryRegressionGivesItsRecordedOutcome) {
  const auto expected = expected_outcomes();
  for (const fs::path& input : files_in(kFuzzDir / "regressions" / GetParam())) {
    const std::string key = GetParam() + "/" + input.filename().string();
    SCOPED_TRACE(key);
    const auto it = expected.find(key);
    ASSERT_NE(it, expected.end()) << "no outcome recorded in tests/fuzz/regressions/expected.tsv";
    try {
      const fuzz::Outcome o = fuzz::run_target(GetParam(), file_bytes(input));
      if (it->second == "accepted") {
        EXPECT_TRUE(o.accepted) << o.error;
      } else {
        ASSERT_FALSE(o.accepted) << "accepted, expected an error containing '" << it->second << "'";
        EXPECT_NE(o.error.find(it->second), std::string::npos) << o.error;
      }
    } catch (const fuzz::ContractBroken& e) {
      ADD_FAILURE() << "contract broken: " << e.what();
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Readers, FuzzTarget, ::testing::ValuesIn(fuzz::target_names()),
                         [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });

TEST(FuzzRegressions, EveryRecordedOutcomeHasItsInput) {
  const std::set<std::string> targets(fuzz::target_names().begin(), fuzz::target_names().end());
  for (const auto& [key, outcome] : expected_outcomes()) {
    const std::string target = key.substr(0, key.find('/'));
    EXPECT_TRUE(targets.count(target)) << key << ": unknown target";
    EXPECT_TRUE(fs::is_regular_file(kFuzzDir / "regressions" / key)) << key << ": input missing";
    EXPECT_FALSE(outcome.empty()) << key;
  }
}

// Every target has a harness source, and every harness source a target (or is a message
// parser's): a reader added to the list without a harness (or the reverse) is caught here.
TEST(FuzzRegressions, EveryTargetHasItsHarness) {
  std::set<std::string> harnesses;
  for (const fs::path& f : files_in(kFuzzDir))
    if (f.filename().string().rfind("fuzz_", 0) == 0 && f.extension() == ".cpp")
      harnesses.insert(f.stem().string().substr(5));
  std::set<std::string> targets(fuzz::target_names().begin(), fuzz::target_names().end());
  for (const std::string& n : fuzz::message_harness_names()) {
    EXPECT_TRUE(fs::is_directory(kFuzzDir / "corpus" / n)) << n << ": no seed corpus";
    targets.insert(n);
  }
  EXPECT_EQ(harnesses, targets);
}

}  // namespace
