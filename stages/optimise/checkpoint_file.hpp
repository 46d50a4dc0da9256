// The optimiser's checkpoint (--checkpoint FILE, --resume FILE): the genetic algorithm's state
// after a generation (GaState), so that a stopped run continues where it stopped and ends as the
// uninterrupted run would have, byte for byte.
//
// Binary, written atomically through formats/file_io.hpp after each generation:
//   "endoproto-ga-checkpoint 1\n", then (stages/optimise/ga_bytes.hpp) the run key, the
//   generation, the stagnation flag, the evaluation count, the history, the best individual and
//   the population (best first).
// The run key names what the run's results depend on (level, seed, every GA and objective setting,
// and a digest of each input file), one "name=value" line each; a checkpoint is resumed only by
// a run with the same key. The number of generations is not in it: a finished run may be resumed
// with more. The bytes are the host's: a checkpoint moves between machines of one architecture
// only, as the build that reads it must match the one that wrote it.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "stages/optimise/genetic_algorithm.hpp"

namespace endoproto {

std::string checkpoint_bytes(const GaState& state, std::string_view run_key);
void write_checkpoint(const std::filesystem::path& path, const GaState& state, std::string_view run_key);

// Throws FormatError(path, field, ...): "format" for another file, "run" naming the first setting
// whose value differs from `run_key`'s, and the field of a damaged or truncated part. The file is
// read whole within formats' read limit.
GaState read_checkpoint(const std::filesystem::path& path, std::string_view run_key);

// 64-bit FNV-1a digest of a file's bytes, as 16 hex digits (for a run key); "-" for an empty path,
// "unreadable" for a file that cannot be opened (its reader reports it).
std::string file_digest(const std::filesystem::path& path);

}  // namespace endoproto
