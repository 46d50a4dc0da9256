// endoproto-compare-centrelines A B: distances, overlap, radius and length errors and topology of
// centreline A against the reference B (stages/centreline/metrics.hpp).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/file_io.hpp"
#include "formats/frame.hpp"
#include "stages/centreline/metrics.hpp"
#include "stages/common/cli_main.hpp"

namespace {

nlohmann::json stats_json(const endoproto::DistanceStats& s) {
  return {{"count", s.count}, {"mean_mm", s.mean_mm}, {"max_mm", s.max_mm}, {"rms_mm", s.rms_mm}};
}

void print_stats(const char* name, const endoproto::DistanceStats& s) {
  std::printf("  %-28s mean %.4f  max %.4f  rms %.4f mm  (%zu points)\n", name, s.mean_mm, s.max_mm,
              s.rms_mm, s.count);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Compare centreline A with the reference B (.vtp .csv .json): mean/max distance both ways, "
      "overlap OV (Schaap et al. 2009), radius error, length error per end, branch and bifurcation "
      "counts.",
      "endoproto-compare-centrelines"};
  std::string a_path, b_path, json_path, frame_a = "lps", frame_b = "lps";
  endoproto::CentrelineMetricsOptions options;
  endoproto::cli::CommonFlags common;
  endoproto::cli::add_common_flags(app, common);
  app.add_option("a", a_path, "Centreline to assess")->required();
  app.add_option("b", b_path, "Reference centreline")->required();
  app.add_option("--frame-a", frame_a, "Frame of A's coordinates when the file carries none (VMTK: ras)")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  app.add_option("--frame-b", frame_b, "Frame of B's coordinates when the file carries none (VMTK: ras)")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  app.add_option("--step", options.sample_step_mm, "Resampling step of both curves before counting (mm)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--exclude-radii", options.node_exclusion_radii,
                 "Core statistics leave out points within this many radii of a reference node")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_flag("--clip-to-reference", options.clip_to_reference,
               "Leave out points of A beyond the reference's source and ends");
  app.add_option("--json", json_path, "Also write the metrics as JSON to this file");

  return endoproto::cli::run(app, argc, argv, [&] {
    endoproto::CentrelineReadOptions ra, rb;
    ra.file_frame = *endoproto::parse_frame(frame_a);
    rb.file_frame = *endoproto::parse_frame(frame_b);
    const endoproto::Centreline a = endoproto::read_centreline(a_path, ra);
    const endoproto::Centreline b = endoproto::read_centreline(b_path, rb);
    const endoproto::CentrelineMetrics m = endoproto::compare_centrelines(a, b, options);

    std::printf("A: %s\nB (reference): %s\n", a_path.c_str(), b_path.c_str());
    std::printf("distance (both resampled every %.3g mm)\n", options.sample_step_mm);
    print_stats("A -> B", m.ours_to_reference);
    print_stats("B -> A", m.reference_to_ours);
    std::printf("  core: beyond %.3g radii of B's nodes\n", options.node_exclusion_radii);
    print_stats("A -> B core", m.ours_to_reference_core);
    print_stats("B -> A core", m.reference_to_ours_core);
    std::printf("overlap OV %.4f  (hits: A %zu/%zu, B %zu/%zu)\n", m.overlap, m.hits_ours, m.points_ours,
                m.hits_reference, m.points_reference);
    std::printf("radius error (core) mean %.2f%%  max %.2f%%  bias %+.2f%%  (%zu points)\n",
                100.0 * m.radius_error_mean, 100.0 * m.radius_error_max, 100.0 * m.radius_bias,
                m.radius_points);
    std::printf("length: A %.2f mm, B %.2f mm (sums over branches)\n", m.length_ours_mm, m.length_reference_mm);
    for (std::size_t i = 0; i < m.end_lengths.size(); ++i) {
      const auto& e = m.end_lengths[i];
      std::printf("  end %zu: source->end B %.2f mm, A %.2f mm, error %+.2f mm (ends %.2f mm apart)\n", i,
                  e.reference_mm, e.ours_mm, e.ours_mm - e.reference_mm, e.end_gap_mm);
    }
    std::printf("length error per end: mean %.2f mm, max %.2f mm\n", m.length_error_mean_mm, m.length_error_max_mm);
    std::printf("branches A %d, B %d; bifurcations A %d, B %d; ends A %d, B %d\n", m.branches_ours,
                m.branches_reference, m.bifurcations_ours, m.bifurcations_reference, m.ends_ours, m.ends_reference);

    if (!json_path.empty()) {
      nlohmann::json j;
      j["a"] = a_path;
      j["b"] = b_path;
      j["units"] = "mm";
      j["options"] = {{"step_mm", options.sample_step_mm},
                      {"exclude_radii", options.node_exclusion_radii},
                      {"clip_to_reference", options.clip_to_reference}};
      j["a_to_b"] = stats_json(m.ours_to_reference);
      j["b_to_a"] = stats_json(m.reference_to_ours);
      j["a_to_b_core"] = stats_json(m.ours_to_reference_core);
      j["b_to_a_core"] = stats_json(m.reference_to_ours_core);
      j["overlap"] = m.overlap;
      j["hits"] = {{"a", m.hits_ours}, {"a_points", m.points_ours}, {"b", m.hits_reference}, {"b_points", m.points_reference}};
      j["radius_error"] = {{"mean", m.radius_error_mean}, {"max", m.radius_error_max}, {"bias", m.radius_bias},
                           {"points", m.radius_points}};
      j["length_mm"] = {{"a", m.length_ours_mm}, {"b", m.length_reference_mm}};
      j["end_lengths"] = nlohmann::json::array();
      for (const auto& e : m.end_lengths)
        j["end_lengths"].push_back({{"b_mm", e.reference_mm}, {"a_mm", e.ours_mm}, {"end_gap_mm", e.end_gap_mm}});
      j["length_error_mm"] = {{"mean", m.length_error_mean_mm}, {"max", m.length_error_max_mm}};
      j["branches"] = {{"a", m.branches_ours}, {"b", m.branches_reference}};
      j["bifurcations"] = {{"a", m.bifurcations_ours}, {"b", m.bifurcations_reference}};
      j["ends"] = {{"a", m.ends_ours}, {"b", m.ends_reference}};
      endoproto::write_file_atomic(json_path, j.dump(2) + "\n");
    }
    return 0;
  });
}
