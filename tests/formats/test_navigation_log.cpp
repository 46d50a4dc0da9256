// The navigation log (formats/navigation_log.hpp): settings and commands round-trip exactly, and
// a damaged log is refused with one line naming the file, the line and the field.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include "formats/error.hpp"
#include "formats/navigation_log.hpp"
#include "tests/support/scratch.hpp"

using namespace endoproto;
namespace fs = std::filesystem;

namespace {

const endoproto::testing::ScratchFolder kScratch("navigation-log");

NavigationSettings settings() {
  NavigationSettings s;
  s.grid = "/data/case/grid.nrrd";
  s.centreline = "/data/case/centreline.vtp";
  s.centreline_frame = "ras";
  s.duct_motion = "/data/case/breathing.json";
  s.design_path = "/data/case/design.json";
  s.design.links.lengths_mm = {5, 5, 5, 5.125};
  s.target_mm = Eigen::Vector3d(6.8, 0.1 / 3.0, 6.1);
  s.target_radius_mm = 1.75;
  s.options.max_speed_mm_s = 12.5;
  s.options.dt_s = 2.5e-4;
  s.options.bend_rate_per_s = 0.7;
  return s;
}

std::vector<NavLoggedCommand> commands() {
  std::vector<NavLoggedCommand> c(5);
  c[0] = {0, 0.0, {NavCommand::Kind::Push, 12.5, NavController::Passive, 0, 0, 1}};
  c[1] = {40, 0.02, {NavCommand::Kind::Controller, 0, NavController::Manual, 0, 0, 2}};
  c[2] = {41, 0.0205, {NavCommand::Kind::Bend, 0, NavController::Passive, 1.0 / 3.0, -1, (std::uint64_t{1} << 53) - 1}};
  c[3] = {41, 0.0205, {NavCommand::Kind::Reset, 0, NavController::Passive, 0, 0, 0}};
  c[4] = {3, 0.0015, {NavCommand::Kind::Push, -2, NavController::Passive, 0, 0, 5}};
  return c;
}

std::string log_text(const std::vector<std::string>& lines) {
  std::string t;
  for (const std::string& l : lines) t += l + "\n";
  return t;
}

std::vector<std::string> good_lines() {
  std::vector<std::string> lines{navigation_settings_line(settings())};
  for (const NavLoggedCommand& c : commands()) lines.push_back(navigation_command_line(c));
  lines.push_back(navigation_end_line(9, 0.0045));
  return lines;
}

// Refused, the message naming `file`, then `line`, then `field`.
void refused(const std::vector<std::string>& lines, const std::string& line, const std::string& field) {
  const fs::path p = kScratch.root() / "bad.jsonl";
  {
    std::ofstream out(p, std::ios::binary);
    out << log_text(lines);
  }
  try {
    read_navigation_log(p);
    ADD_FAILURE() << "accepted: " << log_text(lines);
  } catch (const FormatError& e) {
    const std::string m = e.what();
    const std::string want = p.string() + ": " + line;
    EXPECT_EQ(m.rfind(want, 0), 0u) << m;
    EXPECT_NE(m.find(field, want.size()), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
}

}  // namespace

TEST(NavigationLog, RoundTripsExactly) {
  const NavigationLog log = parse_navigation_log(log_text(good_lines()), "log");
  const NavigationSettings s = settings();
  EXPECT_EQ(log.settings.grid, s.grid);
  EXPECT_EQ(log.settings.centreline, s.centreline);
  EXPECT_EQ(log.settings.centreline_frame, "ras");
  EXPECT_EQ(log.settings.duct_motion, s.duct_motion);
  EXPECT_EQ(log.settings.design_path, s.design_path);
  EXPECT_TRUE(log.settings.design == s.design);
  EXPECT_EQ(log.settings.target_mm, s.target_mm);  // exact: 17 digits
  EXPECT_EQ(log.settings.target_radius_mm, 1.75);
  EXPECT_TRUE(log.settings.options == s.options);
  EXPECT_EQ(log.commands, commands());
  EXPECT_EQ(log.end_step, 9);
  // Without a target, motion or end line.
  NavigationSettings bare = s;
  bare.target_mm.reset();
  bare.duct_motion.reset();
  const NavigationLog b = parse_navigation_log(navigation_settings_line(bare) + "\n", "log");
  EXPECT_FALSE(b.settings.target_mm);
  EXPECT_FALSE(b.settings.duct_motion);
  EXPECT_TRUE(b.commands.empty());
  EXPECT_FALSE(b.end_step);
  // A log cut in the middle of its last line (a crash) is refused, naming that line.
  const std::string text = log_text(good_lines());
  EXPECT_THROW(parse_navigation_log(text.substr(0, text.size() - 10), "log"), FormatError);
}

TEST(NavigationLog, DamagedLogsAreRefusedNamingLineAndField) {
  std::vector<std::string> l = good_lines();
  refused({}, "line 1", "empty");
  refused({"{\"format\":\"endoproto-navigation-log\",\"version\":2}"}, "line 1", "version");
  refused({"{\"format\":\"endoproto-trajectory\",\"version\":1}"}, "line 1", "format");
  refused({"not json"}, "line 1", "json");
  {
    auto s = l;
    s[0].insert(1, "\"extra\":1,");
    refused(s, "line 1", "extra: unknown key");
  }
  {
    auto s = l;
    s[0].replace(s[0].find("\"lengths_mm\":["), 14, "\"lengths_mm\":[-");
    refused(s, "line 1", "design: links.lengths_mm");
  }
  {
    auto s = l;
    s[0].replace(s[0].find("\"dt_s\":"), 7, "\"dt_s\":-");
    refused(s, "line 1", "options.dt_s");
  }
  {
    auto s = l;
    s[2] = R"({"step":40,"time_s":0.02,"command":{"type":"fly"}})";
    refused(s, "line 3", "command.type");
  }
  {
    auto s = l;
    s[1] = R"({"step":0,"time_s":0,"command":{"type":"push","speed_mm_s":13}})";  // beyond 12.5
    refused(s, "line 2", "command.speed_mm_s");
  }
  {
    auto s = l;
    s[2] = R"({"step":-4,"time_s":0.02,"command":{"type":"pause"}})";
    refused(s, "line 3", "step");
  }
  {
    auto s = l;
    s[2] = R"({"step":40,"command":{"type":"pause"}})";
    refused(s, "line 3", "time_s");
  }
  {
    auto s = l;
    s[3] = R"({"step":39,"time_s":0.02,"command":{"type":"pause"}})";  // back in time, no reset
    refused(s, "line 4", "step");
  }
  {
    auto s = l;
    s.insert(s.begin() + 2, "");
    refused(s, "line 3", "empty line");
  }
  {
    auto s = l;
    s.push_back(R"({"step":9,"time_s":0.0045,"command":{"type":"pause"}})");
    refused(s, "line 8", "after the end line");
  }
  {
    auto s = l;
    s.back() = R"({"end_step":2,"time_s":0.001})";  // before the last command's step 3
    refused(s, "line 7", "end_step");
  }
}

// The writer's file is the lines above, each flushed as written (read back while it is still
// open); it never writes over a file.
TEST(NavigationLog, WriterAppendsAndFlushesEveryLineAndNeverOverwrites) {
  const fs::path p = kScratch.root() / "written.jsonl";
  fs::remove(p);
  {
    NavigationLogWriter w(p, settings());
    for (const NavLoggedCommand& c : commands()) {
      w.command(c);
      std::ifstream in(p, std::ios::binary);
      const std::string now((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      EXPECT_EQ(now.substr(now.size() - navigation_command_line(c).size() - 1), navigation_command_line(c) + "\n");
    }
    w.end(9, 0.0045);
    EXPECT_THROW(w.command(commands()[0]), FormatError);
  }
  std::ifstream in(p, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, log_text(good_lines()));
  try {
    NavigationLogWriter again(p, settings());
    ADD_FAILURE() << "a log was written over";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(p.string() + ": already exists"), std::string::npos) << e.what();
  }
  std::ifstream after(p, std::ios::binary);
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(after)), std::istreambuf_iterator<char>()), text);
}
