// The duct-motion specification: its motions against their closed forms, a grid sequence's
// time bracket exact at the frames' own times, and every validation error naming its field.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "formats/duct_motion.hpp"
#include "formats/error.hpp"

using namespace endoproto;

namespace {

const std::string kHead = R"("format": "endoproto-duct-motion", "version": 1)";

DuctMotion parse(const std::string& body) {
  return parse_duct_motion("{" + kHead + (body.empty() ? "" : ", " + body) + "}", "motion.json", ".", false);
}

// The FormatError's field, or "" when the text parses.
std::string error_field(const std::string& body) {
  try {
    parse(body);
  } catch (const FormatError& e) {
    EXPECT_EQ(e.where(), "motion.json");
    return e.field();
  }
  return "";
}

}  // namespace

TEST(DuctMotion, BreathingIsASineAlongTheUnitAxisWithItsDrift) {
  const DuctMotion m =
      parse(R"("breathing": {"axis": [0, 3, 4], "amplitude_mm": 8, "period_s": 4, "phase_rad": 0.5, "drift_mm_s": 0.2})");
  ASSERT_TRUE(m.breathing);
  const BreathingMotion& b = *m.breathing;
  EXPECT_NEAR(b.axis.norm(), 1.0, 1e-15);
  for (double t : {0.0, 0.7, 3.1}) {
    const double w = 2.0 * std::numbers::pi / 4.0;
    const double along = 8.0 * std::sin(w * t + 0.5) + 0.2 * t;
    const double rate = 8.0 * w * std::cos(w * t + 0.5) + 0.2;
    // Truth: the closed form, to rounding.
    EXPECT_NEAR((b.offset_mm(t) - along * Eigen::Vector3d(0, 0.6, 0.8)).norm(), 0.0, 1e-13);
    EXPECT_NEAR((b.velocity_mm_s(t) - rate * Eigen::Vector3d(0, 0.6, 0.8)).norm(), 0.0, 1e-13);
    // The velocity is the offset's derivative: central difference, error O(h^2) ~ 1e-9.
    const double h = 1e-5;
    EXPECT_NEAR(((b.offset_mm(t + h) - b.offset_mm(t - h)) / (2 * h) - b.velocity_mm_s(t)).norm(), 0.0, 1e-7);
  }
}

TEST(DuctMotion, PulsationScalesByItsFraction) {
  const DuctMotion m = parse(R"("pulsation": {"fraction": 0.08, "period_s": 1})");
  ASSERT_TRUE(m.pulsation);
  EXPECT_EQ(m.pulsation->scale(0.0), 0.0);
  EXPECT_NEAR(m.pulsation->scale(0.25), 0.08, 1e-15);
  EXPECT_NEAR(m.pulsation->scale_rate(0.0), 0.08 * 2.0 * std::numbers::pi, 1e-14);
}

TEST(DuctMotion, GridSequenceBracketIsExactAtItsOwnTimes) {
  GridSequenceMotion s;
  s.time_s = {0.0, 0.4, 1.0};
  for (bool periodic : {false, true}) {
    s.periodic = periodic;
    s.period_s = 1.5;
    for (std::size_t f = 0; f < 3; ++f) {
      const auto b = s.bracket(s.time_s[f]);
      EXPECT_EQ(b.i, f);
      EXPECT_EQ(b.w, 0.0);  // exactly: phi(t_f) is frame f's own field
    }
    const auto mid = s.bracket(0.7);
    EXPECT_EQ(mid.i, 1u);
    EXPECT_EQ(mid.j, 2u);
    EXPECT_NEAR(mid.w, 0.5, 1e-15);
    EXPECT_NEAR(mid.w_rate_per_s, 1.0 / 0.6, 1e-12);
  }
  // Periodic: the last frame blends into the first over [1.0, 1.5), and time wraps.
  s.periodic = true;
  auto b = s.bracket(1.25);
  EXPECT_EQ(b.i, 2u);
  EXPECT_EQ(b.j, 0u);
  EXPECT_NEAR(b.w, 0.5, 1e-15);
  b = s.bracket(1.5 + 0.2);
  EXPECT_EQ(b.i, 0u);
  EXPECT_NEAR(b.w, 0.5, 1e-12);
  // Clamped: the first frame before its time, the last after.
  s.periodic = false;
  b = s.bracket(-1.0);
  EXPECT_EQ(b.i, 0u);
  EXPECT_EQ(b.w, 0.0);
  EXPECT_EQ(b.w_rate_per_s, 0.0);
  b = s.bracket(7.0);
  EXPECT_EQ(b.i, 2u);
  EXPECT_EQ(b.j, 2u);
  EXPECT_EQ(b.w_rate_per_s, 0.0);
}

TEST(DuctMotion, GridSequenceFramesResolveAgainstTheFilesFolder) {
  const DuctMotion m = parse_duct_motion(
      "{" + kHead + R"(, "grid_sequence": {"repeat": "periodic", "period_s": 1,
                 "frames": [{"time_s": 0, "grid": "a.mha"}, {"time_s": 0.5, "grid": "sub/b.mha"}]}})",
      "motion.json", "/data/case", false);
  ASSERT_TRUE(m.grid_sequence);
  EXPECT_EQ(m.grid_sequence->paths[1], std::filesystem::path("/data/case/sub/b.mha"));
  EXPECT_TRUE(m.grid_sequence->periodic);
}

TEST(DuctMotion, ValidationNamesTheField) {
  const std::string b = R"("axis": [0, 0, 1], "amplitude_mm": 5, "period_s": 4)";
  EXPECT_EQ(error_field(R"("breathing": {)" + b + "}"), "");
  EXPECT_EQ(error_field(R"("breathing": {)" + b + R"(, "amplitud_mm": 5})"), "breathing.amplitud_mm");
  EXPECT_EQ(error_field(R"("breathing": {"axis": [0, 0, 1], "amplitude_mm": 5, "period_s": -4})"), "breathing.period_s");
  EXPECT_EQ(error_field(R"("breathing": {"axis": [0, 0, 1], "amplitude_mm": 5, "period_s": 0})"), "breathing.period_s");
  // A number beyond double's range is refused by the JSON parser itself.
  EXPECT_EQ(error_field(R"("breathing": {"axis": [0, 0, 1], "amplitude_mm": 1e999, "period_s": 4})"), "json");
  EXPECT_EQ(error_field(R"("breathing": {"axis": [0, 0, 1], "amplitude_mm": -1, "period_s": 4})"), "breathing.amplitude_mm");
  EXPECT_EQ(error_field(R"("breathing": {"axis": [0, 0, 0], "amplitude_mm": 5, "period_s": 4})"), "breathing.axis");
  EXPECT_EQ(error_field(R"("breathing": {"axis": [0, 1], "amplitude_mm": 5, "period_s": 4})"), "breathing.axis");
  EXPECT_EQ(error_field(R"("breathing": {"amplitude_mm": 5, "period_s": 4})"), "breathing.axis");
  EXPECT_EQ(error_field(R"("breathing": {"axis": [0, 0, 1], "period_s": 4})"), "breathing.amplitude_mm");
  EXPECT_EQ(error_field(R"("pulsation": {"fraction": 1.0, "period_s": 1})"), "pulsation.fraction");
  EXPECT_EQ(error_field(R"("pulsation": {"fraction": 0.1, "period_s": -1})"), "pulsation.period_s");
  EXPECT_EQ(error_field(R"("pulsation": {"fraction": 0.1, "period_s": 1, "phase_rad": "x"})"), "pulsation.phase_rad");
  EXPECT_EQ(error_field(R"("pulsation": {"fraction": 0.1, "period_s": 1}, "breathnig": {})"), "breathnig");
  EXPECT_EQ(error_field(""), "breathing");  // no motion at all
  const std::string frames = R"("frames": [{"time_s": 0.5, "grid": "a.mha"}, {"time_s": 0.2, "grid": "b.mha"}])";
  EXPECT_EQ(error_field(R"("grid_sequence": {)" + frames + "}"), "grid_sequence.frames[1].time_s");
  EXPECT_EQ(error_field(R"("grid_sequence": {"repeat": "periodic", "period_s": 0.5, "frames": [{"time_s": 0, "grid": "a"},
            {"time_s": 0.5, "grid": "b"}]})"),
            "grid_sequence.frames[1].time_s");
  EXPECT_EQ(error_field(R"("grid_sequence": {"repeat": "loop", "frames": [{"time_s": 0, "grid": "a"}]})"),
            "grid_sequence.repeat");
  EXPECT_EQ(error_field(R"("grid_sequence": {"frames": [{"time_s": 0}]})"), "grid_sequence.frames[0].grid");
  EXPECT_EQ(error_field(R"("grid_sequence": {"frames": []})"), "grid_sequence.frames");
  EXPECT_EQ(error_field(R"("pulsation": {"fraction": 0.1, "period_s": 1}, "grid_sequence": {"frames": [{"time_s": 0, "grid": "a"}]})"),
            "grid_sequence");
  // Duplicated keys are typos too.
  EXPECT_EQ(error_field(R"("pulsation": {"fraction": 0.1, "fraction": 0.2, "period_s": 1})"), "pulsation.fraction");
  // The format line.
  EXPECT_THROW(parse_duct_motion(R"({"version": 1, "pulsation": {"fraction": 0.1, "period_s": 1}})", "m", ".", false),
               FormatError);
  EXPECT_THROW(parse_duct_motion(R"({"format": "endoproto-duct-motion", "version": 2})", "m", ".", false), FormatError);
}
