#include "stages/common/memory_limit.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <string>

#include "formats/limits.hpp"

namespace endoproto::cli {

namespace {

constexpr const char* kEnv = "ENDOPROTO_MAX_MEMORY_MB";

std::int64_t g_budget_mb = 0;  // 0: none applied yet

std::int64_t physical_memory_mb() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return std::int64_t{1} << 20;  // unknown: 1 TiB, the readers' own limits rule
  return static_cast<std::int64_t>(pages) * page / (1024 * 1024);
}

}  // namespace

MemoryModel memory_model(std::string_view program) {
  // Max RSS (GNU time) of Release builds on S-tube phantoms of 64^3 and 256^3 float32 voxels
  // (0.26 and 16.8 M voxels), fitted by a line; the slope is rounded up with a margin for ducts
  // filling more of the scan. Measured slopes, bytes per voxel: phantom 14.5, convert 11.6,
  // devoxelise 12.4, centreline 7.5, simulate 7.6 (grid loading); render and optimise (level 1)
  // read no voxels and stayed under 100 MiB. The base is the loaded libraries (53 to 87 MiB).
  if (program == "endoproto-phantom") return {64, 16, "output voxel"};
  if (program == "endoproto-convert") return {64, 16, "input voxel"};
  if (program == "endoproto-devoxelise") return {72, 24, "input voxel (the grid at the scan's spacing)"};
  if (program == "endoproto-centreline") return {64, 12, "grid voxel"};
  if (program == "endoproto-simulate") return {64, 12, "grid voxel"};
  if (program == "endoproto-optimise") return {64, 12, "grid voxel (level 1 reads no grid)"};
  if (program == "endoproto-render") return {96, 16, "voxel (it reads meshes only: about 100 MiB for the sample cases)"};
  return {100, 64, "voxel"};
}

std::int64_t default_max_memory_mb() {
  if (const char* text = std::getenv(kEnv)) {
    char* end = nullptr;
    const long long v = std::strtoll(text, &end, 10);
    if (end != text && *end == '\0' && v > 0) return v;
  }
  return physical_memory_mb();
}

std::int64_t memory_budget_mb() { return g_budget_mb > 0 ? g_budget_mb : default_max_memory_mb(); }

void apply_memory_limit(std::string_view program, std::int64_t max_memory_mb) {
  g_budget_mb = max_memory_mb;
  const MemoryModel m = memory_model(program);
  const ReadLimits builtin;
  ReadLimits limits = builtin;
  const double budget = static_cast<double>(max_memory_mb) * 1024.0 * 1024.0;
  const double room = std::max(0.0, budget - m.base_mb * 1024.0 * 1024.0);
  const auto voxels = static_cast<std::int64_t>(room / m.bytes_per_voxel);
  limits.max_voxels = std::clamp<std::int64_t>(voxels, 1, builtin.max_voxels);
  // A file the program reads whole is in memory at least once.
  limits.max_bytes = std::clamp<std::int64_t>(static_cast<std::int64_t>(room), 1, builtin.max_bytes);
  if (limits.max_voxels < builtin.max_voxels)
    limits.max_voxels_origin = std::string(program) + " needs about " + std::to_string(int(m.bytes_per_voxel)) +
                               " bytes per " + std::string(m.per).substr(0, std::string(m.per).find(" (")) +
                               " + " + std::to_string(int(m.base_mb)) + " MiB; memory budget " +
                               std::to_string(max_memory_mb) + " MiB from --max-memory-mb or " + kEnv;
  set_default_limits(limits);
}

void add_memory_limit_flag(CLI::App& app) {
  const std::string program = app.get_name();
  const MemoryModel m = memory_model(program);
  apply_memory_limit(program, default_max_memory_mb());
  app.add_option_function<std::int64_t>(
         "--max-memory-mb", [program](const std::int64_t& mb) { apply_memory_limit(program, mb); },
         "Refuse, before reading it, an input whose peak memory would exceed this many MiB (default: "
         "the machine's physical memory). Peak ~ " +
             std::to_string(int(m.base_mb)) + " MiB + " + std::to_string(int(m.bytes_per_voxel)) + " bytes per " +
             m.per)
      ->envname(kEnv)
      ->check(CLI::Validator(
          [](std::string& text) {
            char* end = nullptr;
            const long long v = std::strtoll(text.c_str(), &end, 10);
            return end != text.c_str() && *end == '\0' && v > 0
                       ? std::string()
                       : "expected a whole number of MiB above 0 (" + std::string(kEnv) + " or the flag), got '" +
                             text + "'";
          },
          "MiB"));
}

}  // namespace endoproto::cli
