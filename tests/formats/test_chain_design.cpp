// ChainDesign JSON: defaults, round trips, validation messages, refusal of unknown keys and wrong
// types, and the shipped sample designs. Truths: the defaults documented in chain_design.hpp,
// exact equality after a round trip, and the exact one-line messages.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "formats/chain_design.hpp"
#include "formats/error.hpp"

using namespace endoproto;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const char* kMinimal = R"({"format": "endoproto-chain-design", "version": 1,
                           "links": {"lengths_mm": [10, 12.5, 8]}})";

// The message of the FormatError that `f` throws, or "no error".
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  }
  return "no error";
}

// Parses the minimal design after `edit` changed its JSON, as file "design.json".
std::string parse_error_after(const std::function<void(json&)>& edit) {
  json j = json::parse(kMinimal);
  edit(j);
  const std::string text = j.dump();
  return error_of([&] { parse_chain_design(text, "design.json"); });
}

// One folder per test: ctest runs tests in parallel, and one test looks for stray temporaries.
fs::path scratch_dir() {
  const fs::path dir = fs::path(ENDOPROTO_BIN_DIR) / ".." / "tests" / "scratch-chain-design" /
                       ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::create_directories(dir);
  return dir;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A design where every field differs from its default.
ChainDesign unusual_design() {
  ChainDesign d;
  d.name = "unusual \"quoted\" name";
  d.description = "line one\nline two, unicode: \xc2\xb5m";
  d.links.lengths_mm = {4.0, 0.1 + 0.2, 1.0 / 3.0, 17.999999999999996};
  d.links.diameter_mm = 2.75;
  d.links.inner_diameter_mm = 1.25;
  d.links.density_kg_m3 = 2700.0;
  d.joints.axis_pattern = AxisPattern::Explicit;
  d.joints.axes = {JointAxis::Y, JointAxis::Y, JointAxis::X, JointAxis::Y};
  d.joints.stiffness_Nmm_per_rad = 0.25;
  d.joints.damping_Nmms_per_rad = 0.003;
  d.joints.limit_deg = 42.5;
  d.joints.limit_stiffness_Nmm_per_rad = 10.0;
  SmaDesign& s = d.sma;
  s.wire_diameter_mm = 0.1;
  s.coil_diameter_mm = 0.8;
  s.active_coils = 12.5;
  s.G_austenite_GPa = 25.0;
  s.G_martensite_GPa = 7.0;
  s.M_f_C = 20.0;
  s.M_s_C = 30.0;
  s.A_s_C = 35.0;
  s.A_f_C = 50.0;
  s.delta_L_mm = 1.5;
  s.lever_arm_mm = 0.8;
  s.prestrain_mm = 0.6;
  s.wire_mass_mg = 1.234;
  s.wire_density_kg_m3 = 6500.0;
  s.heat_capacity_J_per_kgK = 850.0;
  s.latent_heat_J_per_kg = 0.0;
  s.convection_W_per_m2K = 1500.0;
  s.ambient_C = 20.0;
  s.max_power_W = 0.0;
  s.electrical_resistance_ohm = 3.3;
  d.contact.model = ContactModel::HuntCrossley;
  d.contact.stiffness_N_per_mm = 1.5;
  d.contact.damping_Ns_per_mm = 0.0;
  d.contact.hunt_crossley_exponent = 1.0;
  d.contact.hunt_crossley_alpha_s_per_mm = 0.001;
  d.contact.friction_coefficient = 0.0;
  d.contact.friction_regularisation_mm_per_s = 0.5;
  d.contact.points_per_ring = 6;
  d.contact.rings_per_link = 2;
  d.controller.type = ControllerType::Agents;
  d.controller.kp_W_per_rad = 2.0;
  d.controller.ki_W_per_rad_s = 0.0;
  d.controller.agents.threshold_N = 0.05;
  d.controller.agents.yield_gain = 2.5;
  d.controller.agents.opposite_order_fraction = 0.5;
  d.controller.agents.links_per_agent = 2;
  d.base.insertion_speed_mm_per_s = -2.5;
  d.base.max_insertion_force_N = 0.5;
  return d;
}

}  // namespace

// Missing blocks and fields take the defaults documented in chain_design.hpp.
TEST(ChainDesign, MinimalDocumentTakesDocumentedDefaults) {
  const ChainDesign d = parse_chain_design(kMinimal, "min.json");
  ChainDesign expected;
  expected.links.lengths_mm = {10.0, 12.5, 8.0};
  EXPECT_EQ(d, expected);
  // The documented values themselves (a change of default must be a change of documentation).
  EXPECT_EQ(d.links.diameter_mm, 3.0);
  EXPECT_EQ(d.links.inner_diameter_mm, 0.0);
  EXPECT_EQ(d.links.density_kg_m3, 7900.0);
  EXPECT_EQ(d.joints.axis_pattern, AxisPattern::AlternateXY);
  EXPECT_EQ(d.joints.stiffness_Nmm_per_rad, 0.5);
  EXPECT_EQ(d.joints.damping_Nmms_per_rad, 0.01);
  EXPECT_EQ(d.joints.limit_deg, 30.0);
  EXPECT_EQ(d.sma.wire_diameter_mm, 0.15);
  EXPECT_EQ(d.sma.G_austenite_GPa, 22.0);
  EXPECT_EQ(d.sma.G_martensite_GPa, 7.5);
  EXPECT_EQ(d.sma.M_f_C, 42.0);
  EXPECT_EQ(d.sma.M_s_C, 52.0);
  EXPECT_EQ(d.sma.A_s_C, 68.0);
  EXPECT_EQ(d.sma.A_f_C, 78.0);
  EXPECT_FALSE(d.sma.wire_mass_mg.has_value());
  EXPECT_EQ(d.sma.ambient_C, 37.0);
  EXPECT_EQ(d.sma.max_power_W, 1.0);
  EXPECT_EQ(d.contact.model, ContactModel::KelvinVoigt);
  EXPECT_EQ(d.contact.stiffness_N_per_mm, 0.5);
  EXPECT_EQ(d.contact.points_per_ring, 8);
  EXPECT_EQ(d.contact.rings_per_link, 3);
  EXPECT_EQ(d.controller.type, ControllerType::Follow);
  EXPECT_EQ(d.controller.agents.threshold_N, 0.001);
  EXPECT_EQ(d.controller.agents.yield_gain, 1.0);
  EXPECT_EQ(d.controller.agents.opposite_order_fraction, 0.25);
  EXPECT_EQ(d.controller.agents.links_per_agent, 4);
  EXPECT_EQ(d.base.insertion_speed_mm_per_s, 5.0);
  // Axes alternate x, y, x from the base.
  EXPECT_EQ(joint_axis(d, 1), JointAxis::X);
  EXPECT_EQ(joint_axis(d, 2), JointAxis::Y);
  EXPECT_EQ(joint_axis(d, 3), JointAxis::X);
  EXPECT_THROW(joint_axis(d, 4), std::out_of_range);
  EXPECT_THROW(joint_axis(d, 0), std::out_of_range);
  // Sum of lengths: 30.5 mm exactly (dyadic values).
  EXPECT_EQ(chain_length_mm(d), 30.5);
  // Default spring wire: 6450 kg/m^3 * (pi 0.15^2 / 4) mm^2 * (pi 1.0 * 10) mm = 3.5808 mg.
  const double pi = std::acos(-1.0);
  EXPECT_NEAR(sma_wire_mass_mg(d.sma), 6450.0 * pi * 0.0225 / 4.0 * pi * 10.0 * 1e-3, 1e-12);
  EXPECT_NEAR(sma_wire_mass_mg(d.sma), 3.5808, 1e-4);
}

// Write -> read gives the same design, bit for bit (doubles such as 0.1 + 0.2 and 1/3 included).
TEST(ChainDesign, RoundTripThroughFileIsExact) {
  const ChainDesign d = unusual_design();
  validate_chain_design(d, "unusual");
  const fs::path path = scratch_dir() / "unusual.json";
  write_chain_design(path, d);
  const ChainDesign back = read_chain_design(path);
  EXPECT_EQ(back, d);
  EXPECT_EQ(joint_axis(back, 1), JointAxis::Y);
  EXPECT_EQ(joint_axis(back, 3), JointAxis::X);
  EXPECT_EQ(sma_wire_mass_mg(back.sma), 1.234);
  // The text is stable: writing what was read gives the same bytes.
  EXPECT_EQ(to_json_text(back), slurp(path));
  // Defaults survive a round trip as well.
  ChainDesign plain;
  plain.links.lengths_mm = {6.0};
  EXPECT_EQ(parse_chain_design(to_json_text(plain), "plain"), plain);
  // No temporary file is left beside the output.
  for (const auto& entry : fs::directory_iterator(path.parent_path()))
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
}

TEST(ChainDesign, WriteRefusesAnInvalidDesignAndKeepsThePreviousFile) {
  const fs::path path = scratch_dir() / "kept.json";
  ChainDesign good;
  good.links.lengths_mm = {5.0, 5.0};
  write_chain_design(path, good);
  const std::string before = slurp(path);
  ChainDesign bad = good;
  bad.sma.A_f_C = 45.0;
  bad.sma.A_s_C = 50.0;
  EXPECT_EQ(error_of([&] { write_chain_design(path, bad); }),
            path.string() + ": sma.A_f_C: must exceed sma.A_s_C (got 45 <= 50)");
  EXPECT_EQ(slurp(path), before);
  EXPECT_EQ(error_of([&] { read_chain_design(scratch_dir() / "absent.json"); }),
            (scratch_dir() / "absent.json").string() + ": no such file");
}

// Each physical range check, with its exact message.
TEST(ChainDesign, ValidationMessagesNameFileAndJsonPath) {
  struct Case {
    std::function<void(json&)> edit;
    std::string message;
  };
  const Case cases[] = {
      {[](json& j) { j["links"]["lengths_mm"] = json::array(); },
       "links.lengths_mm: needs at least 1 link (got 0)"},
      {[](json& j) { j["links"]["lengths_mm"] = std::vector<double>(1001, 5.0); },
       "links.lengths_mm: at most 1000 links (got 1001)"},
      {[](json& j) { j["links"]["lengths_mm"] = {10, 0, 10}; }, "links.lengths_mm[1]: must be > 0 (got 0)"},
      {[](json& j) { j["links"]["lengths_mm"] = {1000}; }, "links.lengths_mm[0]: must be < 1000 (got 1000)"},
      {[](json& j) { j["links"]["diameter_mm"] = -3; }, "links.diameter_mm: must be > 0 (got -3)"},
      {[](json& j) { j["links"]["inner_diameter_mm"] = 3; },
       "links.inner_diameter_mm: must be below links.diameter_mm (got 3 >= 3)"},
      {[](json& j) { j["links"]["density_kg_m3"] = 0; }, "links.density_kg_m3: must be > 0 (got 0)"},
      {[](json& j) { j["joints"]["axis_pattern"] = {"x", "y"}; },
       "joints.axis_pattern: 2 axes for 3 links (one per joint; joint i joins link i-1 to link i, joint 1 at "
       "the base)"},
      {[](json& j) { j["joints"]["limit_deg"] = 200; }, "joints.limit_deg: must be in [0, 180] (got 200)"},
      {[](json& j) { j["joints"]["stiffness_Nmm_per_rad"] = -0.1; },
       "joints.stiffness_Nmm_per_rad: must be >= 0 (got -0.1)"},
      {[](json& j) { j["sma"]["coil_diameter_mm"] = 0.1; },
       "sma.coil_diameter_mm: must exceed sma.wire_diameter_mm (got 0.1 <= 0.15)"},
      {[](json& j) { j["sma"]["G_martensite_GPa"] = 30; },
       "sma.G_austenite_GPa: must exceed sma.G_martensite_GPa (got 22 <= 30)"},
      {[](json& j) { j["sma"]["M_s_C"] = 40; }, "sma.M_s_C: must exceed sma.M_f_C (got 40 <= 42)"},
      {[](json& j) { j["sma"]["A_s_C"] = 50; j["sma"]["A_f_C"] = 45; },
       "sma.A_f_C: must exceed sma.A_s_C (got 45 <= 50)"},
      {[](json& j) { j["sma"]["A_s_C"] = 41; }, "sma.A_s_C: must be at least sma.M_f_C (got 41 < 42)"},
      {[](json& j) { j["sma"]["A_s_C"] = 45; j["sma"]["A_f_C"] = 50; },
       "sma.A_f_C: must be at least sma.M_s_C (got 50 < 52)"},
      {[](json& j) { j["sma"]["ambient_C"] = -300; }, "sma.ambient_C: must be above absolute zero (got -300)"},
      {[](json& j) { j["sma"]["max_power_W"] = -1; }, "sma.max_power_W: must be >= 0 (got -1)"},
      {[](json& j) { j["sma"]["convection_W_per_m2K"] = 0; }, "sma.convection_W_per_m2K: must be > 0 (got 0)"},
      {[](json& j) { j["sma"]["wire_mass_mg"] = -2; }, "sma.wire_mass_mg: must be > 0 (got -2)"},
      {[](json& j) { j["contact"]["hunt_crossley_exponent"] = 0.5; },
       "contact.hunt_crossley_exponent: must be in [1, 3] (got 0.5)"},
      {[](json& j) { j["contact"]["points_per_ring"] = 0; }, "contact.points_per_ring: must be in [1, 1024] (got 0)"},
      {[](json& j) {
         j["links"]["lengths_mm"] = std::vector<double>(1000, 5.0);
         j["contact"]["points_per_ring"] = 100;
         j["contact"]["rings_per_link"] = 20;
       },
       "contact.points_per_ring: 100 x 20 x 1000 links = 2000000 interaction points exceeds the limit of 1000000"},
      {[](json& j) { j["controller"]["agents"]["links_per_agent"] = 1; },
       "controller.agents.links_per_agent: must be in [2, 1000] (got 1)"},
      {[](json& j) { j["controller"]["agents"]["opposite_order_fraction"] = 1.5; },
       "controller.agents.opposite_order_fraction: must be in [0, 1] (got 1.5)"},
      {[](json& j) { j["controller"]["agents"]["yield_gain"] = -1; },
       "controller.agents.yield_gain: must be >= 0 (got -1)"},
      {[](json& j) { j["base"]["max_insertion_force_N"] = 0; }, "base.max_insertion_force_N: must be > 0 (got 0)"},
  };
  for (const Case& c : cases) EXPECT_EQ(parse_error_after(c.edit), "design.json: " + c.message);

  // Non-finite values cannot come from JSON, but can from code that fills the struct.
  ChainDesign d;
  d.links.lengths_mm = {5.0, std::nan(""), 5.0};
  EXPECT_EQ(error_of([&] { validate_chain_design(d, "ga"); }), "ga: links.lengths_mm[1]: must be a finite number (got nan)");
  d.links.lengths_mm = {5.0};
  d.sma.ambient_C = INFINITY;
  EXPECT_EQ(error_of([&] { validate_chain_design(d, "ga"); }), "ga: sma.ambient_C: must be a finite number (got inf)");
  d.sma.ambient_C = 37.0;
  d.base.insertion_speed_mm_per_s = std::nan("");
  EXPECT_EQ(error_of([&] { validate_chain_design(d, "ga"); }),
            "ga: base.insertion_speed_mm_per_s: must be a finite number (got nan)");
  d.base.insertion_speed_mm_per_s = 5.0;
  d.joints.axes = {JointAxis::X};  // axes without the Explicit pattern would be lost on writing
  EXPECT_EQ(error_of([&] { validate_chain_design(d, "ga"); }),
            "ga: joints.axis_pattern: alternate_xy takes no explicit axes (got 1)");
  d.joints.axes.clear();
  EXPECT_EQ(error_of([&] { validate_chain_design(d, "ga"); }), "no error");
  // JSON text must be UTF-8: refused before anything is written.
  d.name = "bad \xff byte";
  EXPECT_EQ(error_of([&] { validate_chain_design(d, "ga"); }), "ga: name: is not valid UTF-8");
  d.name = "truncated \xc2";
  EXPECT_EQ(error_of([&] { validate_chain_design(d, "ga"); }), "ga: name: is not valid UTF-8");
  d.name = "";
  d.description = "overlong \xc0\xaf slash";
  EXPECT_EQ(error_of([&] { validate_chain_design(d, "ga"); }), "ga: description: is not valid UTF-8");
}

TEST(ChainDesign, UnknownKeysAreRefusedWithTheirPath) {
  EXPECT_EQ(parse_error_after([](json& j) { j["sma"]["Af_C"] = 70; }), "design.json: sma.Af_C: unknown key");
  EXPECT_EQ(parse_error_after([](json& j) { j["lnks"] = json::object(); }), "design.json: lnks: unknown key");
  EXPECT_EQ(parse_error_after([](json& j) { j["controller"]["agents"]["gain"] = 1; }),
            "design.json: controller.agents.gain: unknown key");
  EXPECT_EQ(parse_error_after([](json& j) { j["links"]["length_mm"] = 3; }),
            "design.json: links.length_mm: unknown key");
}

TEST(ChainDesign, WrongTypesNameTheElement) {
  EXPECT_EQ(parse_error_after([](json& j) { j["links"]["lengths_mm"] = {1, 2, 3, "x", 5}; }),
            "design.json: links.lengths_mm[3]: expected a number");
  EXPECT_EQ(parse_error_after([](json& j) { j["links"]["lengths_mm"] = 10; }),
            "design.json: links.lengths_mm: expected an array of numbers");
  EXPECT_EQ(parse_error_after([](json& j) { j["links"]["diameter_mm"] = true; }),
            "design.json: links.diameter_mm: expected a number");
  EXPECT_EQ(parse_error_after([](json& j) { j["name"] = 5; }), "design.json: name: expected a string");
  EXPECT_EQ(parse_error_after([](json& j) { j["sma"] = json::array(); }), "design.json: sma: expected an object");
  EXPECT_EQ(parse_error_after([](json& j) { j["contact"]["points_per_ring"] = 2.5; }),
            "design.json: contact.points_per_ring: expected an integer (got 2.5)");
  EXPECT_EQ(parse_error_after([](json& j) { j["contact"]["points_per_ring"] = 1e12; }),
            "design.json: contact.points_per_ring: integer out of range");
  EXPECT_EQ(parse_error_after([](json& j) { j["contact"]["rings_per_link"] = 4.0; }), "no error");
  EXPECT_EQ(parse_error_after([](json& j) { j["contact"]["model"] = "spring"; }),
            "design.json: contact.model: expected \"kelvin_voigt\" or \"hunt_crossley\" (got \"spring\")");
  EXPECT_EQ(parse_error_after([](json& j) { j["controller"]["type"] = "pid"; }),
            "design.json: controller.type: expected \"passive\", \"follow\" or \"agents\" (got \"pid\")");
  EXPECT_EQ(parse_error_after([](json& j) { j["joints"]["axis_pattern"] = {"x", "z", "y"}; }),
            "design.json: joints.axis_pattern[1]: expected \"x\" or \"y\"");
  EXPECT_EQ(parse_error_after([](json& j) { j["joints"]["axis_pattern"] = "alternate_yx"; }),
            "design.json: joints.axis_pattern: expected \"alternate_xy\" or an array of \"x\"/\"y\", one per joint");
  EXPECT_EQ(parse_error_after([](json& j) { j["controller"]["agents"] = 3; }),
            "design.json: controller.agents: expected an object");
}

TEST(ChainDesign, DocumentStructureErrors) {
  auto parse = [](const std::string& text) { return error_of([&] { parse_chain_design(text, "design.json"); }); };
  EXPECT_EQ(parse(R"({"format": "endoproto-chain-design", "version": 1,
                     "links": {"lengths_mm": [5]}, "sma": {"A_f_C": 80, "A_f_C": 81}})"),
            "design.json: sma.A_f_C: duplicate key");
  EXPECT_EQ(parse(R"({"format": "endoproto-chain-design", "version": 1, "version": 1,
                     "links": {"lengths_mm": [5]}})"),
            "design.json: version: duplicate key");
  EXPECT_EQ(parse(R"({"version": 1, "links": {"lengths_mm": [5]}})"),
            "design.json: format: missing (expected \"endoproto-chain-design\")");
  EXPECT_EQ(parse(R"({"format": "endoproto-chain", "version": 1, "links": {"lengths_mm": [5]}})"),
            "design.json: format: expected \"endoproto-chain-design\" (got \"endoproto-chain\")");
  EXPECT_EQ(parse(R"({"format": "endoproto-chain-design", "version": 2, "links": {"lengths_mm": [5]}})"),
            "design.json: version: unsupported version 2 (this build reads 1)");
  EXPECT_EQ(parse(R"({"format": "endoproto-chain-design", "version": 1})"),
            "design.json: links: missing (links.lengths_mm is required)");
  EXPECT_EQ(parse(R"({"format": "endoproto-chain-design", "version": 1, "links": {}})"),
            "design.json: links.lengths_mm: missing (one length per link, base first)");
  EXPECT_EQ(parse("[1, 2]"), "design.json: expected a JSON object");
  const std::string syntax = parse(R"({"format": "endoproto-chain-design", "version": 1,)");
  EXPECT_EQ(syntax.rfind("design.json: json: parse error at line 1", 0), 0u) << syntax;
  EXPECT_EQ(parse("").rfind("design.json: json: ", 0), 0u);
  // A number beyond double range is a document error, not a crash or an infinity.
  const std::string overflow = parse(R"({"format": "endoproto-chain-design", "version": 1,
                                        "links": {"lengths_mm": [1e400]}})");
  EXPECT_EQ(overflow.rfind("design.json: json: number overflow", 0), 0u) << overflow;
  // Deep nesting is refused before it costs anything.
  const std::string deep = R"({"format": "endoproto-chain-design", "version": 1, "x": )" +
                           std::string(100000, '[') + std::string(100000, ']') + "}";
  std::string deep_path = "x";
  for (int i = 0; i < 62; ++i) deep_path += "[0]";  // root object + "x" + 62 arrays = 64 levels
  EXPECT_EQ(parse(deep), "design.json: " + deep_path + ": nesting deeper than 64 levels");
}

// The shipped designs validate and carry every field (they are written in canonical form, so a
// new field or default shows up as a difference here).
TEST(ChainDesign, SampleDesignsValidate) {
  const fs::path dir = fs::path(ENDOPROTO_SOURCE_DIR) / "samples" / "designs";
  const ChainDesign fig4 = read_chain_design(dir / "fig4-15-links.json");
  EXPECT_EQ(fig4.link_count(), 15);
  for (double l : fig4.links.lengths_mm) EXPECT_EQ(l, 10.0);
  EXPECT_EQ(fig4.controller.type, ControllerType::Follow);
  EXPECT_EQ(to_json_text(fig4), slurp(dir / "fig4-15-links.json"));

  const ChainDesign aorta = read_chain_design(dir / "default.json");
  EXPECT_EQ(aorta.link_count(), 31);
  // Sized for an abdominal aorta: 150-250 mm long, narrower than the smallest lumen (radius 3 mm).
  EXPECT_GE(chain_length_mm(aorta), 150.0);
  EXPECT_LE(chain_length_mm(aorta), 250.0);
  EXPECT_LT(aorta.links.diameter_mm, 2.0 * 3.0);
  EXPECT_EQ(to_json_text(aorta), slurp(dir / "default.json"));
}
