#include "stages/optimise/level1_objective.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "formats/error.hpp"

namespace endoproto {

namespace {

constexpr int kCodes = 1 << kLevel1LengthBits;

unsigned gray_from_code(unsigned c) { return c ^ (c >> 1); }
unsigned code_from_gray(unsigned g) {
  unsigned c = g;
  for (unsigned s = g >> 1; s != 0; s >>= 1) c ^= s;
  return c;
}

const Level1Settings& checked(const Level1Settings& s) {
  const auto bad = [](const std::string& what) { throw std::invalid_argument(what); };
  if (s.max_links < 1 || s.max_links > 1000) bad("max_links: must lie in [1, 1000]");
  if (!(std::isfinite(s.min_length_mm) && s.min_length_mm > 0.0)) bad("min_length_mm: must be finite and > 0");
  if (!(std::isfinite(s.length_step_mm) && s.length_step_mm > 0.0)) bad("length_step_mm: must be finite and > 0");
  if (!(std::isfinite(s.k) && s.k > 0.0)) bad("k: must be finite and > 0");
  if (!std::isfinite(s.n_max)) bad("n_max: must be finite");
  if (s.follow.progression_steps < 1) bad("progression_steps: must be at least 1");
  if (s.follow.samples_per_step < 1) bad("samples_per_step: must be at least 1");
  if (!(s.follow.joint_limit_deg > 0.0 && s.follow.joint_limit_deg <= 180.0))
    bad("joint_limit_deg: must lie in (0, 180]");
  return s;
}

double longest(const Level1Settings& s) { return s.min_length_mm + (kCodes - 1) * s.length_step_mm; }

}  // namespace

double good_factor(double n_links, double n_max, double k) {
  return 2.0 / std::numbers::pi * (std::numbers::pi - std::atan(k * (n_links - n_max)));
}

Level1Objective::Level1Objective(Trajectory trajectory, const Level1Settings& settings)
    : settings_(checked(settings)),
      follower_(std::move(trajectory), settings.max_links * longest(settings)) {
  layout_.bit_genes = settings_.max_links;
  layout_.bits_per_gene = kLevel1LengthBits;
  layout_.integers = {{"n_links", 1, settings_.max_links}};
  const Trajectory& t = follower_.trajectory();
  const double reach = follower_.max_chain_length_mm();
  if (t.target_arc_mm() > reach) {
    std::ostringstream s;
    s.precision(5);
    s << "lies " << t.target_arc_mm() << " mm along the trajectory, beyond the longest chain (" << settings_.max_links
      << " x " << longest(settings_) << " mm = " << reach << " mm): unreachable";
    fail(t.where, "target", s.str());
  }
}

std::vector<std::string> Level1Objective::figure_names() const {
  return {"n_links", "total_length_mm", "reached_index", "target_index", "dist", "max_distance_mm",
          "mean_distance_mm", "good"};
}

double Level1Objective::longest_length_mm() const { return longest(settings_); }

std::vector<double> Level1Objective::decode(const Genome& g) const {
  const int n = static_cast<int>(std::clamp<long>(g.integers.at(0), 1, settings_.max_links));
  // Gene 0 is the head's link; lengths are listed base first, as in a ChainDesign.
  std::vector<double> lengths(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j)
    lengths[static_cast<std::size_t>(n - 1 - j)] =
        settings_.min_length_mm + settings_.length_step_mm * code_from_gray(bit_gene_value(layout_, g, j));
  return lengths;
}

Genome Level1Objective::encode(std::span<const double> lengths, std::string_view where) const {
  if (lengths.empty() || lengths.size() > static_cast<std::size_t>(settings_.max_links))
    fail(where, "links.lengths_mm",
         "level 1 expresses 1 to " + std::to_string(settings_.max_links) + " links (got " +
             std::to_string(lengths.size()) + ")");
  Genome g;
  g.bits.assign(static_cast<std::size_t>(layout_.bit_count()), 0);
  g.integers = {static_cast<long>(lengths.size())};
  for (std::size_t j = 0; j < lengths.size(); ++j) {
    const double c = (lengths[j] - settings_.min_length_mm) / settings_.length_step_mm;
    const long code = std::lround(c);
    if (!std::isfinite(c) || std::abs(c - double(code)) > 1e-6 || code < 0 || code >= kCodes) {
      std::ostringstream s;
      s << lengths[j] << " mm is not a level-1 length (" << settings_.min_length_mm << " to " << longest(settings_)
        << " mm by " << settings_.length_step_mm << " mm)";
      fail(where, "links.lengths_mm[" + std::to_string(j) + "]", s.str());
    }
    set_bit_gene_value(layout_, g, static_cast<int>(lengths.size() - 1 - j), gray_from_code(static_cast<unsigned>(code)));
  }
  return g;
}

Evaluation Level1Objective::evaluate(const Genome& genome, const EvaluationContext&) const {
  const std::vector<double> lengths = decode(genome);
  const FollowResult r = follower_.follow(lengths, settings_.follow, false);
  const double n = double(lengths.size());
  const double good = good_factor(n, settings_.n_max, settings_.k);
  double total = 0.0;
  for (double l : lengths) total += l;
  Evaluation e;
  e.fitness = good * double(r.reached_index) * std::exp(-settings_.k * r.dist);
  e.figures = {n,      total, double(r.reached_index), double(follower_.trajectory().target_index), r.dist,
               r.max_gap_mm, r.mean_gap_mm, good};
  return e;
}

double Level1Objective::distance(const Genome& a, const Genome& b) const {
  // Compared from the head, as the genes are laid out.
  const std::vector<double> la = decode(a), lb = decode(b);
  const std::size_t common = std::min(la.size(), lb.size());
  double d = double(std::max(la.size(), lb.size()) - common);
  const double range = longest(settings_) - settings_.min_length_mm;
  for (std::size_t j = 0; j < common; ++j) d += std::abs(la[la.size() - 1 - j] - lb[lb.size() - 1 - j]) / range;
  return d / settings_.max_links;
}

Level1Figures Level1Objective::figures(const Genome& genome, const Evaluation& e) const {
  Level1Figures f;
  f.f = e.fitness;
  f.n_links = static_cast<int>(e.figures.at(0));
  f.total_length_mm = e.figures.at(1);
  f.reached_index = static_cast<int>(e.figures.at(2));
  f.target_index = static_cast<int>(e.figures.at(3));
  f.dist = e.figures.at(4);
  f.max_distance_mm = e.figures.at(5);
  // The optimiser's evaluations skip the mean (it is not in f): computed here for the record.
  f.mean_distance_mm = std::isnan(e.figures.at(6))
                           ? follower_.follow(decode(genome), settings_.follow, true).mean_gap_mm
                           : e.figures.at(6);
  f.good = e.figures.at(7);
  f.link_lengths_mm = decode(genome);
  return f;
}

}  // namespace endoproto
