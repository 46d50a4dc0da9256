// Level 1 of the optimisation: geometric (Dumont, Kuhl, Bidaud, ISR 2002, section 2.3.4,
// equations 1 and 2). A chain of link lengths is pushed kinematically along the trajectory
// (trajectory_follower.hpp) and scored by
//     f = good * i * exp(-k * dist),   good = (2 / pi) * (pi - arctan(k * (n_links - n_max)))
// i the highest trajectory index the head reaches (saturated at the target's), dist the sum of
// the chain's gaps (mm) over the progression.
// Genome (genome.hpp): an integer gene n_links in [1, max_links], then max_links 3-bit Gray-coded
// length codes (4 + 2 c mm: 4 to 18 mm by 2 mm), gene 0 the head's link. A count gene, not a
// 'used' bit per link, so a chain grows or shrinks at its base (which enters last) and keeps the
// tip that already follows; unexpressed genes are kept for a chain that regrows.
// k = 0.01: stopping short pays only once the gap exceeds 1 / (10 k) = 10 mm, so a chain that
// follows within a few mm is pushed to the target. n_max = 30, the size of the paper's design.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "stages/optimise/objective.hpp"
#include "stages/optimise/trajectory_follower.hpp"

namespace endoproto {

struct Level1Settings {
  int max_links = 40;            // the genome's capacity, in [1, 1000]
  double min_length_mm = 4.0;    // length of code 0
  double length_step_mm = 2.0;   // between consecutive codes; 3 bits give 8 lengths
  double k = 0.01;               // the paper's k, in both good and exp(-k dist)
  double n_max = 30.0;           // link count at which good = 2
  FollowSettings follow;         // insertion step, joint limit (the base design's limit_deg)
};

constexpr int kLevel1LengthBits = 3;

// Equation 2: 3 for n << n_max, 2 at n = n_max, towards 1 for n >> n_max.
double good_factor(double n_links, double n_max, double k);

// The figures of one evaluation, in Evaluation::figures order.
struct Level1Figures {
  double f = 0.0;
  int n_links = 0;
  double total_length_mm = 0.0;
  int reached_index = 0, target_index = 0;
  double dist = 0.0, max_distance_mm = 0.0, mean_distance_mm = 0.0, good = 0.0;
  std::vector<double> link_lengths_mm;
};

class Level1Objective : public Objective {
 public:
  // Throws std::invalid_argument naming a bad setting, and FormatError(trajectory.where,
  // "target", ...) when the target lies farther along the trajectory than the longest chain the
  // genome can express (max_links x the longest length) can reach.
  Level1Objective(Trajectory trajectory, const Level1Settings& settings);

  const GenomeLayout& layout() const override { return layout_; }
  // Figures: n_links, total_length_mm, reached_index, target_index, dist, max_distance_mm,
  // mean_distance_mm (NaN: evaluations skip it, figures() computes it), good.
  std::vector<std::string> figure_names() const override;
  Evaluation evaluate(const Genome& genome, const EvaluationContext& context) const override;
  // Phenotype distance: over max(n_a, n_b) link positions, a missing link counts 1 and two
  // lengths |a - b| / (longest - shortest); divided by max_links.
  double distance(const Genome& a, const Genome& b) const override;

  std::vector<double> decode(const Genome& genome) const;
  // The genome expressing these lengths (unexpressed genes at code 0). Throws
  // FormatError(where, "links.lengths_mm...", ...) when a length is not on the genome's grid or
  // there are more than max_links.
  Genome encode(std::span<const double> lengths_mm, std::string_view where) const;
  Level1Figures figures(const Genome& genome, const Evaluation& evaluation) const;

  double longest_length_mm() const;
  const Level1Settings& settings() const { return settings_; }
  const TrajectoryFollower& follower() const { return follower_; }

 private:
  Level1Settings settings_;
  GenomeLayout layout_;
  TrajectoryFollower follower_;
};

}  // namespace endoproto
