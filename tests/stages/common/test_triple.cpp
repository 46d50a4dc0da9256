#include "stages/common/triple.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

namespace {

using endoproto::cli::expected_triple;
using endoproto::cli::parse_triple;
using endoproto::cli::UsageError;

std::string usage_message(const std::string& text, bool one_for_all = false) {
  try {
    parse_triple<double>("--point", text, expected_triple("X,Y,Z in mm"), one_for_all);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

TEST(Triple, ParsesThreeNumbers) {
  EXPECT_EQ(parse_triple<double>("--p", "1,-2.5,3e2", expected_triple("X,Y,Z")), (std::array<double, 3>{1, -2.5, 300}));
  EXPECT_EQ(parse_triple<double>("--p", " 1 , 2,3 ", expected_triple("X,Y,Z")), (std::array<double, 3>{1, 2, 3}));
  EXPECT_EQ(parse_triple<std::int64_t>("--size", "64,56,72", expected_triple("N,N,N")),
            (std::array<std::int64_t, 3>{64, 56, 72}));
}

TEST(Triple, OneValueStandsForAllThreeOnlyWhenAsked) {
  EXPECT_EQ(parse_triple<std::int64_t>("--size", "40", expected_triple("N"), true),
            (std::array<std::int64_t, 3>{40, 40, 40}));
  EXPECT_EQ(usage_message("40"), "--point: expected X,Y,Z in mm, got '40'");
  EXPECT_EQ(usage_message("1,2", true), "--point: expected X,Y,Z in mm, got '1,2'");
}

TEST(Triple, RejectsWrongCountsAndNonNumbers) {
  for (const std::string text : {"", "1,2", "1,2,3,4", "1,,3", "1,2,x", "1,2,3mm", "1,nan,3", "inf,0,0", "1;2;3"})
    EXPECT_EQ(usage_message(text), "--point: expected X,Y,Z in mm, got '" + text + "'") << text;
  EXPECT_THROW(parse_triple<std::int64_t>("--size", "1,2.5,3", expected_triple("N,N,N")), UsageError);
}

TEST(Triple, MessageTellsTheCountFromTheBadItem) {
  auto message = [](const std::string& text, std::optional<std::string_view> item) {
    return item ? "'" + std::string(*item) + "' is not a number" : "three values, not '" + text + "'";
  };
  auto what = [&](const std::string& text) {
    try {
      parse_triple<double>("--spacing", text, message, true);
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(what("0.5,abc,1"), "--spacing: 'abc' is not a number");
  EXPECT_EQ(what("0.5,,1"), "--spacing: '' is not a number");
  EXPECT_EQ(what("0.5,1"), "--spacing: three values, not '0.5,1'");
}

TEST(Triple, ThrowsTheCallersErrorType) {
  EXPECT_THROW((parse_triple<double, std::invalid_argument>("--target", "1,2", expected_triple("X,Y,Z"))),
               std::invalid_argument);
  try {
    parse_triple<double, std::invalid_argument>("--target", "1,2", expected_triple("X,Y,Z"));
  } catch (const UsageError&) {
    FAIL() << "a UsageError exits 2; this caller asked for exit 1";
  } catch (const std::invalid_argument&) {
  }
}

}  // namespace
