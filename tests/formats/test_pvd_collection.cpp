// The ParaView collection (.pvd): its datasets in order with their times and parts, times to 17
// significant digits (they read back to the same double), and names XML would need to escape,
// negative parts and non-finite times refused with nothing written.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "formats/error.hpp"
#include "formats/pvd_collection.hpp"
#include "tests/support/scratch.hpp"

using namespace endoproto;
namespace fs = std::filesystem;

namespace {

const endoproto::testing::ScratchFolder kScratch("pvd-collection");

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST(PvdCollection, ListsEachDatasetWithItsTimeAndPart) {
  const fs::path p = kScratch.root() / "run.pvd";
  const double t1 = 0.1 + 0.2;  // not a short decimal
  write_pvd_collection(p, {{0.0, 0, "run-series/duct_00000.vtp"}, {0.0, 1, "run-series/chain_00000.vtp"},
                           {t1, 0, "run-series/duct_00030.vtp"}});
  const std::string x = read_text(p);
  EXPECT_NE(x.find(R"(<VTKFile type="Collection" version="0.1">)"), std::string::npos) << x;
  const std::size_t a = x.find(R"(timestep="0" part="0" file="run-series/duct_00000.vtp")");
  const std::size_t b = x.find(R"(timestep="0" part="1" file="run-series/chain_00000.vtp")");
  const std::size_t c = x.find(R"(part="0" file="run-series/duct_00030.vtp")");
  ASSERT_NE(a, std::string::npos) << x;
  ASSERT_NE(b, std::string::npos) << x;
  ASSERT_NE(c, std::string::npos) << x;
  EXPECT_LT(a, b);
  EXPECT_LT(b, c);
  const std::size_t at = x.rfind("timestep=\"", c);
  EXPECT_EQ(std::stod(x.substr(at + 10)), t1);  // 17 digits read back to the same double
}

TEST(PvdCollection, RefusesWhatItCannotWrite) {
  const fs::path p = kScratch.root() / "bad.pvd";
  auto refused = [&](const std::vector<PvdDataSet>& d, const std::string& field) {
    fs::remove(p);
    try {
      write_pvd_collection(p, d);
      ADD_FAILURE() << "accepted " << field;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(p));
  };
  refused({{0.0, 0, "a.vtp"}, {std::numeric_limits<double>::quiet_NaN(), 0, "b.vtp"}}, "datasets[1].time_s");
  refused({{0.0, -1, "a.vtp"}}, "datasets[0].part");
  refused({{0.0, 0, "a&b.vtp"}}, "datasets[0].file");
  refused({{0.0, 0, "a\"b.vtp"}}, "datasets[0].file");
}
