#include "formats/chain_design.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/json_fields.hpp"

namespace endoproto {

namespace {

using json = nlohmann::json;
using ordered_json = nlohmann::ordered_json;
using json_fields::Fields;
using json_fields::num;

constexpr const char* kFormat = "endoproto-chain-design";
constexpr int kVersion = 1;
constexpr int kMaxLinks = 1000;
constexpr double kMaxLengthMm = 1000.0;
constexpr std::int64_t kMaxInteractionPoints = 1000000;
constexpr std::int64_t kMaxFileBytes = std::int64_t{16} << 20;
constexpr double kAbsoluteZeroC = -273.15;

const json& empty_object() {
  static const json e = json::object();
  return e;
}

void read_links(Fields& top, LinkDesign& d) {
  const json* j = top.object("links");
  if (!j) fail(top.where(), "links", "missing (links.lengths_mm is required)");
  Fields f(*j, "links", top.where());
  const json* lengths = f.find("lengths_mm");
  const std::string lpath = f.path_of("lengths_mm");
  if (!lengths) fail(top.where(), lpath, "missing (one length per link, base first)");
  if (!lengths->is_array()) fail(top.where(), lpath, "expected an array of numbers");
  if (lengths->size() > std::size_t{kMaxLinks})
    fail(top.where(), lpath, "at most " + std::to_string(kMaxLinks) + " links (got " +
                                 std::to_string(lengths->size()) + ")");
  d.lengths_mm.clear();
  d.lengths_mm.reserve(lengths->size());
  for (std::size_t i = 0; i < lengths->size(); ++i)
    d.lengths_mm.push_back(f.as_number((*lengths)[i], lpath + "[" + std::to_string(i) + "]"));
  d.diameter_mm = f.number("diameter_mm", d.diameter_mm);
  d.inner_diameter_mm = f.number("inner_diameter_mm", d.inner_diameter_mm);
  d.density_kg_m3 = f.number("density_kg_m3", d.density_kg_m3);
  f.finish();
}

void read_joints(Fields& top, JointDesign& d) {
  const json* j = top.object("joints");
  Fields f(j ? *j : empty_object(), "joints", top.where());
  if (const json* pattern = f.find("axis_pattern")) {
    const std::string ppath = f.path_of("axis_pattern");
    if (pattern->is_string() && pattern->get<std::string>() == "alternate_xy") {
      d.axis_pattern = AxisPattern::AlternateXY;
      d.axes.clear();
    } else if (pattern->is_array()) {
      if (pattern->size() > std::size_t{kMaxLinks})
        fail(top.where(), ppath, "at most " + std::to_string(kMaxLinks) + " axes (got " +
                                     std::to_string(pattern->size()) + ")");
      d.axis_pattern = AxisPattern::Explicit;
      d.axes.clear();
      for (std::size_t i = 0; i < pattern->size(); ++i) {
        const json& a = (*pattern)[i];
        if (a == "x") d.axes.push_back(JointAxis::X);
        else if (a == "y") d.axes.push_back(JointAxis::Y);
        else fail(top.where(), ppath + "[" + std::to_string(i) + "]", "expected \"x\" or \"y\"");
      }
    } else {
      fail(top.where(), ppath, "expected \"alternate_xy\" or an array of \"x\"/\"y\", one per joint");
    }
  }
  d.stiffness_Nmm_per_rad = f.number("stiffness_Nmm_per_rad", d.stiffness_Nmm_per_rad);
  d.damping_Nmms_per_rad = f.number("damping_Nmms_per_rad", d.damping_Nmms_per_rad);
  d.limit_deg = f.number("limit_deg", d.limit_deg);
  d.limit_stiffness_Nmm_per_rad = f.number("limit_stiffness_Nmm_per_rad", d.limit_stiffness_Nmm_per_rad);
  f.finish();
}

void read_sma(Fields& top, SmaDesign& d) {
  const json* j = top.object("sma");
  Fields f(j ? *j : empty_object(), "sma", top.where());
  d.wire_diameter_mm = f.number("wire_diameter_mm", d.wire_diameter_mm);
  d.coil_diameter_mm = f.number("coil_diameter_mm", d.coil_diameter_mm);
  d.active_coils = f.number("active_coils", d.active_coils);
  d.G_austenite_GPa = f.number("G_austenite_GPa", d.G_austenite_GPa);
  d.G_martensite_GPa = f.number("G_martensite_GPa", d.G_martensite_GPa);
  d.M_f_C = f.number("M_f_C", d.M_f_C);
  d.M_s_C = f.number("M_s_C", d.M_s_C);
  d.A_s_C = f.number("A_s_C", d.A_s_C);
  d.A_f_C = f.number("A_f_C", d.A_f_C);
  d.delta_L_mm = f.number("delta_L_mm", d.delta_L_mm);
  d.lever_arm_mm = f.number("lever_arm_mm", d.lever_arm_mm);
  d.prestrain_mm = f.number("prestrain_mm", d.prestrain_mm);
  d.wire_mass_mg = f.optional_number("wire_mass_mg");
  d.wire_density_kg_m3 = f.number("wire_density_kg_m3", d.wire_density_kg_m3);
  d.heat_capacity_J_per_kgK = f.number("heat_capacity_J_per_kgK", d.heat_capacity_J_per_kgK);
  d.latent_heat_J_per_kg = f.number("latent_heat_J_per_kg", d.latent_heat_J_per_kg);
  d.convection_W_per_m2K = f.number("convection_W_per_m2K", d.convection_W_per_m2K);
  d.ambient_C = f.number("ambient_C", d.ambient_C);
  d.max_power_W = f.number("max_power_W", d.max_power_W);
  d.electrical_resistance_ohm = f.number("electrical_resistance_ohm", d.electrical_resistance_ohm);
  f.finish();
}

const char* contact_model_name(ContactModel m) {
  return m == ContactModel::HuntCrossley ? "hunt_crossley" : "kelvin_voigt";
}

const char* controller_type_name(ControllerType t) {
  switch (t) {
    case ControllerType::Passive: return "passive";
    case ControllerType::Follow: return "follow";
    case ControllerType::Agents: return "agents";
  }
  return "?";
}

void read_contact(Fields& top, ContactDesign& d) {
  const json* j = top.object("contact");
  Fields f(j ? *j : empty_object(), "contact", top.where());
  const std::string model = f.text("model", contact_model_name(d.model));
  if (model == "kelvin_voigt") d.model = ContactModel::KelvinVoigt;
  else if (model == "hunt_crossley") d.model = ContactModel::HuntCrossley;
  else fail(top.where(), f.path_of("model"), "expected \"kelvin_voigt\" or \"hunt_crossley\" (got \"" + model + "\")");
  d.stiffness_N_per_mm = f.number("stiffness_N_per_mm", d.stiffness_N_per_mm);
  d.damping_Ns_per_mm = f.number("damping_Ns_per_mm", d.damping_Ns_per_mm);
  d.hunt_crossley_exponent = f.number("hunt_crossley_exponent", d.hunt_crossley_exponent);
  d.hunt_crossley_alpha_s_per_mm = f.number("hunt_crossley_alpha_s_per_mm", d.hunt_crossley_alpha_s_per_mm);
  d.friction_coefficient = f.number("friction_coefficient", d.friction_coefficient);
  d.friction_regularisation_mm_per_s =
      f.number("friction_regularisation_mm_per_s", d.friction_regularisation_mm_per_s);
  d.points_per_ring = f.integer("points_per_ring", d.points_per_ring);
  d.rings_per_link = f.integer("rings_per_link", d.rings_per_link);
  f.finish();
}

void read_controller(Fields& top, ControllerDesign& d) {
  const json* j = top.object("controller");
  Fields f(j ? *j : empty_object(), "controller", top.where());
  const std::string type = f.text("type", controller_type_name(d.type));
  if (type == "passive") d.type = ControllerType::Passive;
  else if (type == "follow") d.type = ControllerType::Follow;
  else if (type == "agents") d.type = ControllerType::Agents;
  else fail(top.where(), f.path_of("type"), "expected \"passive\", \"follow\" or \"agents\" (got \"" + type + "\")");
  d.kp_W_per_rad = f.number("kp_W_per_rad", d.kp_W_per_rad);
  d.ki_W_per_rad_s = f.number("ki_W_per_rad_s", d.ki_W_per_rad_s);
  const json* a = f.object("agents");
  Fields fa(a ? *a : empty_object(), f.path_of("agents"), top.where());
  d.agents.threshold_N = fa.number("threshold_N", d.agents.threshold_N);
  d.agents.yield_gain = fa.number("yield_gain", d.agents.yield_gain);
  d.agents.opposite_order_fraction = fa.number("opposite_order_fraction", d.agents.opposite_order_fraction);
  d.agents.links_per_agent = fa.integer("links_per_agent", d.agents.links_per_agent);
  fa.finish();
  f.finish();
}

void read_base(Fields& top, BaseDesign& d) {
  const json* j = top.object("base");
  Fields f(j ? *j : empty_object(), "base", top.where());
  d.insertion_speed_mm_per_s = f.number("insertion_speed_mm_per_s", d.insertion_speed_mm_per_s);
  d.max_insertion_force_N = f.number("max_insertion_force_N", d.max_insertion_force_N);
  f.finish();
}

// Range checks with the JSON path of the field in every message.
class Checker {
 public:
  explicit Checker(std::string_view where) : where_(where) {}

  void finite(const std::string& field, double x) const {
    if (!std::isfinite(x)) fail(where_, field, "must be a finite number (got " + num(x) + ")");
  }
  void positive(const std::string& field, double x, double below = INFINITY) const {
    finite(field, x);
    if (!(x > 0.0)) fail(where_, field, "must be > 0 (got " + num(x) + ")");
    if (!(x < below)) fail(where_, field, "must be < " + num(below) + " (got " + num(x) + ")");
  }
  void non_negative(const std::string& field, double x) const {
    finite(field, x);
    if (!(x >= 0.0)) fail(where_, field, "must be >= 0 (got " + num(x) + ")");
  }
  void in_range(const std::string& field, double x, double lo, double hi) const {
    finite(field, x);
    if (!(x >= lo && x <= hi))
      fail(where_, field, "must be in [" + num(lo) + ", " + num(hi) + "] (got " + num(x) + ")");
  }
  void int_range(const std::string& field, int x, int lo, int hi) const {
    if (x < lo || x > hi)
      fail(where_, field, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (got " +
                              std::to_string(x) + ")");
  }
  // `field` (value x) must exceed `other` (value y), strictly or not.
  void exceeds(const std::string& field, double x, const std::string& other, double y, bool strict) const {
    if (strict ? x > y : x >= y) return;
    fail(where_, field, (strict ? "must exceed " : "must be at least ") + other + " (got " + num(x) +
                            (strict ? " <= " : " < ") + num(y) + ")");
  }

 private:
  std::string where_;
};

// nlohmann::json refuses to write invalid UTF-8, so free text is checked before it is written.
bool valid_utf8(std::string_view s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    int extra;
    std::uint32_t cp;
    if (c < 0x80) { ++i; continue; }
    if ((c & 0xE0) == 0xC0) { extra = 1; cp = c & 0x1F; }
    else if ((c & 0xF0) == 0xE0) { extra = 2; cp = c & 0x0F; }
    else if ((c & 0xF8) == 0xF0) { extra = 3; cp = c & 0x07; }
    else return false;
    if (i + static_cast<std::size_t>(extra) >= s.size()) return false;  // truncated sequence
    for (int k = 1; k <= extra; ++k) {
      const unsigned char cc = static_cast<unsigned char>(s[i + k]);
      if ((cc & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (cc & 0x3F);
    }
    static const std::uint32_t kMin[4] = {0, 0x80, 0x800, 0x10000};
    if (cp < kMin[extra] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += static_cast<std::size_t>(extra) + 1;
  }
  return true;
}

}  // namespace

JointAxis joint_axis(const ChainDesign& design, int joint) {
  if (joint < 1 || joint > design.link_count())
    throw std::out_of_range("joint_axis: joint " + std::to_string(joint) + " outside [1, " +
                            std::to_string(design.link_count()) + "]");
  if (design.joints.axis_pattern == AxisPattern::Explicit)
    return design.joints.axes.at(static_cast<std::size_t>(joint - 1));
  return joint % 2 == 1 ? JointAxis::X : JointAxis::Y;
}

double chain_length_mm(const ChainDesign& design) {
  double sum = 0.0;
  for (double l : design.links.lengths_mm) sum += l;
  return sum;
}

double sma_wire_mass_mg(const SmaDesign& sma) {
  if (sma.wire_mass_mg) return *sma.wire_mass_mg;
  const double pi = 3.14159265358979323846;
  const double section_mm2 = pi * sma.wire_diameter_mm * sma.wire_diameter_mm / 4.0;
  const double wire_length_mm = pi * sma.coil_diameter_mm * sma.active_coils;
  // kg/m^3 * mm^3 = 1e-9 kg = 1e-3 mg
  return sma.wire_density_kg_m3 * section_mm2 * wire_length_mm * 1e-3;
}

void validate_chain_design(const ChainDesign& d, std::string_view where) {
  const Checker c(where);
  if (!valid_utf8(d.name)) fail(where, "name", "is not valid UTF-8");
  if (!valid_utf8(d.description)) fail(where, "description", "is not valid UTF-8");

  const LinkDesign& l = d.links;
  const std::size_t n = l.lengths_mm.size();
  if (n < 1) fail(where, "links.lengths_mm", "needs at least 1 link (got 0)");
  if (n > std::size_t{kMaxLinks})
    fail(where, "links.lengths_mm",
         "at most " + std::to_string(kMaxLinks) + " links (got " + std::to_string(n) + ")");
  for (std::size_t i = 0; i < n; ++i)
    c.positive("links.lengths_mm[" + std::to_string(i) + "]", l.lengths_mm[i], kMaxLengthMm);
  c.positive("links.diameter_mm", l.diameter_mm, kMaxLengthMm);
  c.non_negative("links.inner_diameter_mm", l.inner_diameter_mm);
  if (!(l.inner_diameter_mm < l.diameter_mm))
    fail(where, "links.inner_diameter_mm",
         "must be below links.diameter_mm (got " + num(l.inner_diameter_mm) + " >= " + num(l.diameter_mm) + ")");
  c.positive("links.density_kg_m3", l.density_kg_m3);

  const JointDesign& j = d.joints;
  if (j.axis_pattern == AxisPattern::Explicit && j.axes.size() != n)
    fail(where, "joints.axis_pattern",
         std::to_string(j.axes.size()) + " axes for " + std::to_string(n) +
             " links (one per joint; joint i joins link i-1 to link i, joint 1 at the base)");
  if (j.axis_pattern == AxisPattern::AlternateXY && !j.axes.empty())
    fail(where, "joints.axis_pattern",
         "alternate_xy takes no explicit axes (got " + std::to_string(j.axes.size()) + ")");
  c.non_negative("joints.stiffness_Nmm_per_rad", j.stiffness_Nmm_per_rad);
  c.non_negative("joints.damping_Nmms_per_rad", j.damping_Nmms_per_rad);
  c.positive("joints.limit_deg", j.limit_deg);
  c.in_range("joints.limit_deg", j.limit_deg, 0.0, 180.0);
  c.non_negative("joints.limit_stiffness_Nmm_per_rad", j.limit_stiffness_Nmm_per_rad);

  const SmaDesign& s = d.sma;
  c.positive("sma.wire_diameter_mm", s.wire_diameter_mm, kMaxLengthMm);
  c.positive("sma.coil_diameter_mm", s.coil_diameter_mm, kMaxLengthMm);
  c.exceeds("sma.coil_diameter_mm", s.coil_diameter_mm, "sma.wire_diameter_mm", s.wire_diameter_mm, true);
  c.positive("sma.active_coils", s.active_coils, 1e6);
  c.positive("sma.G_austenite_GPa", s.G_austenite_GPa);
  c.positive("sma.G_martensite_GPa", s.G_martensite_GPa);
  // Heating must stiffen the spring, or the pair cannot actuate.
  c.exceeds("sma.G_austenite_GPa", s.G_austenite_GPa, "sma.G_martensite_GPa", s.G_martensite_GPa, true);
  for (const auto& [field, t] : {std::pair<const char*, double>{"sma.M_f_C", s.M_f_C},
                                 {"sma.M_s_C", s.M_s_C}, {"sma.A_s_C", s.A_s_C}, {"sma.A_f_C", s.A_f_C},
                                 {"sma.ambient_C", s.ambient_C}}) {
    c.finite(field, t);
    if (!(t > kAbsoluteZeroC)) fail(where, field, "must be above absolute zero (got " + num(t) + ")");
  }
  c.exceeds("sma.M_s_C", s.M_s_C, "sma.M_f_C", s.M_f_C, true);
  c.exceeds("sma.A_f_C", s.A_f_C, "sma.A_s_C", s.A_s_C, true);
  c.exceeds("sma.A_s_C", s.A_s_C, "sma.M_f_C", s.M_f_C, false);
  c.exceeds("sma.A_f_C", s.A_f_C, "sma.M_s_C", s.M_s_C, false);
  c.positive("sma.delta_L_mm", s.delta_L_mm, kMaxLengthMm);
  c.positive("sma.lever_arm_mm", s.lever_arm_mm, kMaxLengthMm);
  c.non_negative("sma.prestrain_mm", s.prestrain_mm);
  if (s.wire_mass_mg) c.positive("sma.wire_mass_mg", *s.wire_mass_mg);
  c.positive("sma.wire_density_kg_m3", s.wire_density_kg_m3);
  c.positive("sma.heat_capacity_J_per_kgK", s.heat_capacity_J_per_kgK);
  c.non_negative("sma.latent_heat_J_per_kg", s.latent_heat_J_per_kg);
  // Cooling is passive: without convection a heated spring never relaxes.
  c.positive("sma.convection_W_per_m2K", s.convection_W_per_m2K);
  c.non_negative("sma.max_power_W", s.max_power_W);
  c.positive("sma.electrical_resistance_ohm", s.electrical_resistance_ohm);

  const ContactDesign& k = d.contact;
  c.non_negative("contact.stiffness_N_per_mm", k.stiffness_N_per_mm);
  c.non_negative("contact.damping_Ns_per_mm", k.damping_Ns_per_mm);
  c.in_range("contact.hunt_crossley_exponent", k.hunt_crossley_exponent, 1.0, 3.0);
  c.non_negative("contact.hunt_crossley_alpha_s_per_mm", k.hunt_crossley_alpha_s_per_mm);
  c.non_negative("contact.friction_coefficient", k.friction_coefficient);
  c.positive("contact.friction_regularisation_mm_per_s", k.friction_regularisation_mm_per_s);
  c.int_range("contact.points_per_ring", k.points_per_ring, 1, 1024);
  c.int_range("contact.rings_per_link", k.rings_per_link, 1, 1024);
  const std::int64_t points = std::int64_t{k.points_per_ring} * k.rings_per_link * static_cast<std::int64_t>(n);
  if (points > kMaxInteractionPoints)
    fail(where, "contact.points_per_ring",
         std::to_string(k.points_per_ring) + " x " + std::to_string(k.rings_per_link) + " x " +
             std::to_string(n) + " links = " + std::to_string(points) +
             " interaction points exceeds the limit of " + std::to_string(kMaxInteractionPoints));

  const ControllerDesign& r = d.controller;
  c.non_negative("controller.kp_W_per_rad", r.kp_W_per_rad);
  c.non_negative("controller.ki_W_per_rad_s", r.ki_W_per_rad_s);
  c.non_negative("controller.agents.threshold_N", r.agents.threshold_N);
  c.non_negative("controller.agents.yield_gain", r.agents.yield_gain);
  c.in_range("controller.agents.opposite_order_fraction", r.agents.opposite_order_fraction, 0.0, 1.0);
  c.int_range("controller.agents.links_per_agent", r.agents.links_per_agent, 2, kMaxLinks);

  c.finite("base.insertion_speed_mm_per_s", d.base.insertion_speed_mm_per_s);
  c.positive("base.max_insertion_force_N", d.base.max_insertion_force_N);
}

ChainDesign parse_chain_design(std::string_view json_text, std::string_view where) {
  const json root = json_fields::parse_object(json_text, where);
  Fields top(root, "", where);

  json_fields::check_format_and_version(top, kFormat, kVersion);

  ChainDesign d;
  d.name = top.text("name", "");
  d.description = top.text("description", "");
  read_links(top, d.links);
  read_joints(top, d.joints);
  read_sma(top, d.sma);
  read_contact(top, d.contact);
  read_controller(top, d.controller);
  read_base(top, d.base);
  top.finish();
  validate_chain_design(d, where);
  return d;
}

std::string to_json_text(const ChainDesign& d) {
  ordered_json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["name"] = d.name;
  j["description"] = d.description;

  ordered_json links;
  links["lengths_mm"] = d.links.lengths_mm;
  links["diameter_mm"] = d.links.diameter_mm;
  links["inner_diameter_mm"] = d.links.inner_diameter_mm;
  links["density_kg_m3"] = d.links.density_kg_m3;
  j["links"] = links;

  ordered_json joints;
  if (d.joints.axis_pattern == AxisPattern::AlternateXY) {
    joints["axis_pattern"] = "alternate_xy";
  } else {
    ordered_json axes = ordered_json::array();
    for (JointAxis a : d.joints.axes) axes.push_back(a == JointAxis::X ? "x" : "y");
    joints["axis_pattern"] = axes;
  }
  joints["stiffness_Nmm_per_rad"] = d.joints.stiffness_Nmm_per_rad;
  joints["damping_Nmms_per_rad"] = d.joints.damping_Nmms_per_rad;
  joints["limit_deg"] = d.joints.limit_deg;
  joints["limit_stiffness_Nmm_per_rad"] = d.joints.limit_stiffness_Nmm_per_rad;
  j["joints"] = joints;

  const SmaDesign& s = d.sma;
  ordered_json sma;
  sma["wire_diameter_mm"] = s.wire_diameter_mm;
  sma["coil_diameter_mm"] = s.coil_diameter_mm;
  sma["active_coils"] = s.active_coils;
  sma["G_austenite_GPa"] = s.G_austenite_GPa;
  sma["G_martensite_GPa"] = s.G_martensite_GPa;
  sma["M_f_C"] = s.M_f_C;
  sma["M_s_C"] = s.M_s_C;
  sma["A_s_C"] = s.A_s_C;
  sma["A_f_C"] = s.A_f_C;
  sma["delta_L_mm"] = s.delta_L_mm;
  sma["lever_arm_mm"] = s.lever_arm_mm;
  sma["prestrain_mm"] = s.prestrain_mm;
  sma["wire_mass_mg"] = s.wire_mass_mg ? ordered_json(*s.wire_mass_mg) : ordered_json(nullptr);
  sma["wire_density_kg_m3"] = s.wire_density_kg_m3;
  sma["heat_capacity_J_per_kgK"] = s.heat_capacity_J_per_kgK;
  sma["latent_heat_J_per_kg"] = s.latent_heat_J_per_kg;
  sma["convection_W_per_m2K"] = s.convection_W_per_m2K;
  sma["ambient_C"] = s.ambient_C;
  sma["max_power_W"] = s.max_power_W;
  sma["electrical_resistance_ohm"] = s.electrical_resistance_ohm;
  j["sma"] = sma;

  const ContactDesign& k = d.contact;
  ordered_json contact;
  contact["model"] = contact_model_name(k.model);
  contact["stiffness_N_per_mm"] = k.stiffness_N_per_mm;
  contact["damping_Ns_per_mm"] = k.damping_Ns_per_mm;
  contact["hunt_crossley_exponent"] = k.hunt_crossley_exponent;
  contact["hunt_crossley_alpha_s_per_mm"] = k.hunt_crossley_alpha_s_per_mm;
  contact["friction_coefficient"] = k.friction_coefficient;
  contact["friction_regularisation_mm_per_s"] = k.friction_regularisation_mm_per_s;
  contact["points_per_ring"] = k.points_per_ring;
  contact["rings_per_link"] = k.rings_per_link;
  j["contact"] = contact;

  ordered_json controller;
  controller["type"] = controller_type_name(d.controller.type);
  controller["kp_W_per_rad"] = d.controller.kp_W_per_rad;
  controller["ki_W_per_rad_s"] = d.controller.ki_W_per_rad_s;
  ordered_json agents;
  agents["threshold_N"] = d.controller.agents.threshold_N;
  agents["yield_gain"] = d.controller.agents.yield_gain;
  agents["opposite_order_fraction"] = d.controller.agents.opposite_order_fraction;
  agents["links_per_agent"] = d.controller.agents.links_per_agent;
  controller["agents"] = agents;
  j["controller"] = controller;

  ordered_json base;
  base["insertion_speed_mm_per_s"] = d.base.insertion_speed_mm_per_s;
  base["max_insertion_force_N"] = d.base.max_insertion_force_N;
  j["base"] = base;

  return j.dump(2) + "\n";
}

ChainDesign read_chain_design(const std::filesystem::path& path) {
  const std::string text = read_file_bytes(path, kMaxFileBytes);
  return parse_chain_design(text, path.string());
}

void write_chain_design(const std::filesystem::path& path, const ChainDesign& design) {
  validate_chain_design(design, path.string());
  write_file_atomic(path, to_json_text(design));
}

}  // namespace endoproto
