// The client message parser (stages/navigate/messages.hpp): every type, every field's range and
// type, unknown keys, NaN and infinity texts, the size bound, deep nesting, non-objects. An
// error is one line naming the field.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "stages/navigate/messages.hpp"
#include "tests/fuzz/client_message_contract.hpp"

using namespace endoproto;
using namespace endoproto::nav;

namespace {

const SessionLimits kLimits{20.0};

Command ok(const std::string& text) {
  const ParseResult r = parse_client_message(text, kLimits);
  EXPECT_TRUE(r.command.has_value()) << text << ": " << r.error;
  EXPECT_TRUE(r.error.empty()) << text;
  return r.command.value_or(Command{});
}

// Refused with a one-line error that contains `names`.
void refused(const std::string& text, const std::string& names) {
  const ParseResult r = parse_client_message(text, kLimits);
  EXPECT_FALSE(r.command.has_value()) << text;
  EXPECT_NE(r.error.find(names), std::string::npos) << text << " -> " << r.error;
  EXPECT_EQ(r.error.find('\n'), std::string::npos) << r.error;
}

}  // namespace

TEST(Messages, EveryTypeParses) {
  Command c = ok(R"({"type":"push","speed_mm_s":5,"seq":12})");
  EXPECT_EQ(c.kind, Command::Kind::Push);
  EXPECT_EQ(c.speed_mm_s, 5.0);
  EXPECT_EQ(c.seq, 12u);
  c = ok(R"({"type":"push","speed_mm_s":-20})");
  EXPECT_EQ(c.speed_mm_s, -20.0);
  EXPECT_EQ(c.seq, 0u);
  EXPECT_EQ(ok(R"({"type":"pause"})").kind, Command::Kind::Pause);
  EXPECT_EQ(ok(R"({"type":"resume","seq":1})").kind, Command::Kind::Resume);
  EXPECT_EQ(ok(R"( {"type" : "reset"} )").kind, Command::Kind::Reset);
  for (NavController n : {NavController::Passive, NavController::Follow, NavController::Agents, NavController::Manual}) {
    c = ok(std::string(R"({"type":"controller","name":")") + controller_name(n) + "\"}");
    EXPECT_EQ(c.kind, Command::Kind::Controller);
    EXPECT_EQ(c.controller, n);
    EXPECT_EQ(parse_controller(controller_name(n)), n);
  }
  c = ok(R"({"type":"bend","x":0.5,"y":-1})");
  EXPECT_EQ(c.kind, Command::Kind::Bend);
  EXPECT_EQ(c.bend_x, 0.5);
  EXPECT_EQ(c.bend_y, -1.0);
}

TEST(Messages, RangesAreChecked) {
  ok(R"({"type":"push","speed_mm_s":20})");
  refused(R"({"type":"push","speed_mm_s":20.000001})", "speed_mm_s");
  refused(R"({"type":"push","speed_mm_s":-21})", "speed_mm_s");
  refused(R"({"type":"push"})", "speed_mm_s");
  refused(R"({"type":"bend","x":1.0000001,"y":0})", "x");
  refused(R"({"type":"bend","x":0,"y":-1.5})", "y");
  refused(R"({"type":"bend","x":0})", "y");
  // seq: a non-negative integer below 2^53.
  EXPECT_EQ(ok(R"({"type":"pause","seq":9007199254740991})").seq, 9007199254740991u);
  EXPECT_EQ(ok(R"({"type":"pause","seq":3.0})").seq, 3u);
  refused(R"({"type":"pause","seq":9007199254740992})", "seq");
  refused(R"({"type":"pause","seq":-1})", "seq");
  refused(R"({"type":"pause","seq":1.5})", "seq");
  refused(R"({"type":"pause","seq":1e300})", "seq");
}

TEST(Messages, TypesAndKeysAreChecked) {
  refused(R"({"type":"push","speed_mm_s":"5"})", "speed_mm_s");
  refused(R"({"type":"push","speed_mm_s":true})", "speed_mm_s");
  refused(R"({"type":"push","speed_mm_s":null})", "speed_mm_s");
  refused(R"({"type":"pause","seq":"1"})", "seq");
  refused(R"({"type":"controller","name":3})", "name");
  refused(R"({"type":"controller","name":"autopilot"})", "name");
  refused(R"({"type":"controller"})", "name");
  refused(R"({"type":"jump"})", "type");
  refused(R"({"type":5})", "type");
  refused(R"({"speed_mm_s":5})", "type");
  // Known keys only, and only those of the message's type.
  refused(R"({"type":"push","speed_mm_s":5,"sped":1})", "sped");
  refused(R"({"type":"pause","speed_mm_s":5})", "speed_mm_s");
  refused(R"({"type":"bend","x":0,"y":0,"z":0})", "z");
  refused(R"({"type":"pause","type":"reset"})", "duplicate key");
}

TEST(Messages, NonFiniteNumbersAndBadJsonAreRefused) {
  for (const char* number : {"NaN", "nan", "Infinity", "-Infinity", "inf", "1e400", "-1e400", "0x10", "+5", ".5"})
    refused(std::string(R"({"type":"push","speed_mm_s":)") + number + "}", "message");
  refused(R"({"type":"pause"} x)", "json");
  refused(R"({"type":"pause")", "json");
  refused("", "json");
  refused("{\"type\":\"pa\xff\"}", "json");  // invalid UTF-8
}

TEST(Messages, NonObjectsAreRefused) {
  for (const char* text : {"[]", "5", "\"push\"", "null", "true", R"([{"type":"pause"}])"})
    refused(text, "expected a JSON object");
}

TEST(Messages, SizeAndNestingAreBounded) {
  std::string padded = R"({"type":"pause"})";
  padded.append(kMaxMessageBytes - padded.size(), ' ');
  EXPECT_EQ(padded.size(), kMaxMessageBytes);
  ok(padded);
  refused(padded + " ", "bytes");
  // The size bound comes first: a huge text is refused without being parsed.
  refused(std::string(1 << 20, '['), "bytes");
  std::string deep = R"({"type":"pause","x":)";
  deep += std::string(100, '[') + std::string(100, ']') + "}";
  ASSERT_LE(deep.size(), kMaxMessageBytes);
  refused(deep, "nesting");
}

// The fuzz harness's contract (tests/fuzz/client_message_contract.hpp) over its seed corpus and
// over a deterministic sweep of truncations and byte flips of every seed.
TEST(Messages, FuzzContractHoldsOnTheSeedCorpus) {
  namespace fs = std::filesystem;
  const fs::path corpus = fs::path(ENDOPROTO_SOURCE_DIR) / "tests/fuzz/corpus/client_message";
  int seeds = 0, accepted = 0;
  for (const auto& e : fs::directory_iterator(corpus)) {
    std::ifstream in(e.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ++seeds;
    accepted += parse_client_message(bytes, SessionLimits{fuzz::kClientMessageMaxSpeed}).command.has_value();
    for (std::size_t cut = 0; cut <= bytes.size(); ++cut)
      ASSERT_NO_THROW(fuzz::check_client_message(bytes.substr(0, cut))) << e.path() << " cut " << cut;
    for (std::size_t i = 0; i < bytes.size(); ++i)
      for (const char c : {'\0', '"', '9', '-', '.', 'e', '}', '\xff'}) {
        std::string m = bytes;
        m[i] = c;
        ASSERT_NO_THROW(fuzz::check_client_message(m)) << e.path() << " byte " << i;
      }
  }
  EXPECT_GE(seeds, 10);
  EXPECT_EQ(accepted, seeds - 1);  // every seed but the array is a valid message
}
