// Each program's peak memory as a function of the size of what it reads, and the budget that
// refuses an input beyond it before the work (and its allocations) starts.
//
// The budget is --max-memory-mb, else the environment variable ENDOPROTO_MAX_MEMORY_MB, else the
// machine's physical memory. It lowers the readers' limits of formats/limits.hpp: a volume or
// grid may hold at most (budget - base) / bytes_per_voxel voxels, and no file read may exceed the
// budget. The readers check those limits on the header, before they allocate.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <string_view>

namespace endoproto::cli {

// Peak resident memory ~ base_mb + bytes_per_voxel * voxels, measured (max RSS) on phantoms of
// 64^3 to 192^3 voxels; what the voxels are is `per`.
struct MemoryModel {
  double base_mb;
  double bytes_per_voxel;
  const char* per;  // "input voxel", "grid voxel", ...
};

// The model of `program` ("endoproto-devoxelise", ...); a conservative one for an unknown name.
MemoryModel memory_model(std::string_view program);

// ENDOPROTO_MAX_MEMORY_MB when set and valid (a positive integer), else physical memory in MiB.
std::int64_t default_max_memory_mb();

// Lowers formats' default read limits to what `max_memory_mb` allows `program`.
void apply_memory_limit(std::string_view program, std::int64_t max_memory_mb);

// The budget last applied (the flag's, else the default's), MiB: for a program whose peak also
// grows with settings other than its input's size (the optimiser's population).
std::int64_t memory_budget_mb();

// Adds --max-memory-mb to `app` (its help states the program's model) and applies the default
// budget at once, and the given one when it is parsed. An invalid value is a usage error.
void add_memory_limit_flag(CLI::App& app);

}  // namespace endoproto::cli
