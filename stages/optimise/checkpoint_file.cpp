#include "stages/optimise/checkpoint_file.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/limits.hpp"
#include "stages/optimise/ga_bytes.hpp"

namespace endoproto {

namespace {

constexpr std::string_view kMagic = "endoproto-ga-checkpoint 1\n";

// The first line of `a` that `b` does not hold, for the message.
std::string first_difference(std::string_view a, std::string_view b) {
  std::istringstream sa{std::string(a)}, sb{std::string(b)};
  for (std::string la, lb; std::getline(sa, la);) {
    if (!std::getline(sb, lb) || la != lb) return la + " (this run: " + (lb.empty() ? "none" : lb) + ")";
  }
  return "a setting of this run";
}

}  // namespace

std::string checkpoint_bytes(const GaState& st, std::string_view run_key) {
  ByteWriter w;
  w.put_string(run_key);
  w.put<std::int64_t>(st.generation);
  w.put<std::uint8_t>(st.stopped_on_stagnation ? 1 : 0);
  w.put<std::int64_t>(st.evaluations);
  w.put<std::uint64_t>(st.history.size());
  for (const GenerationRecord& r : st.history) w.put(r);
  w.put(st.best);
  w.put<std::uint64_t>(st.population.size());
  for (const Individual& i : st.population) w.put(i);
  return std::string(kMagic) + w.take();
}

void write_checkpoint(const std::filesystem::path& path, const GaState& state, std::string_view run_key) {
  write_file_atomic(path, checkpoint_bytes(state, run_key));
}

GaState read_checkpoint(const std::filesystem::path& path, std::string_view run_key) {
  const std::string where = path.string();
  const std::string bytes = read_file_bytes(path, default_limits().max_bytes);
  if (bytes.compare(0, kMagic.size(), kMagic) != 0)
    fail(where, "format", "not an endoproto-ga-checkpoint 1 file (--checkpoint writes them)");
  ByteReader r(std::string_view(bytes).substr(kMagic.size()), where);
  const std::string key = r.get_string("run");
  if (key != run_key)
    fail(where, "run", "made by another run: " + first_difference(key, run_key) + "; resume with the same settings");
  GaState st;
  st.generation = static_cast<int>(r.get<std::int64_t>("generation"));
  st.stopped_on_stagnation = r.get<std::uint8_t>("stopped_on_stagnation") != 0;
  st.evaluations = static_cast<long>(r.get<std::int64_t>("evaluations"));
  // A record is 56 bytes, an individual at least 40: counts beyond the bytes left are refused
  // before anything is reserved.
  const std::uint64_t records = r.get<std::uint64_t>("history");
  if (records > r.left() / 56) fail(where, "history", "count beyond the file's size");
  for (std::uint64_t i = 0; i < records; ++i) st.history.push_back(r.get_record("history"));
  st.best = r.get_individual("best");
  const std::uint64_t n = r.get<std::uint64_t>("population");
  if (n > r.left() / 40) fail(where, "population", "count beyond the file's size");
  st.population.reserve(static_cast<std::size_t>(n));
  for (std::uint64_t i = 0; i < n; ++i) st.population.push_back(r.get_individual("population"));
  if (r.left() != 0) fail(where, "population", "bytes after the last individual");
  if (st.history.size() != static_cast<std::size_t>(st.generation) + 1)
    fail(where, "history", "holds " + std::to_string(st.history.size()) + " generations, the state is at " +
                               std::to_string(st.generation));
  return st;
}

std::string file_digest(const std::filesystem::path& path) {
  if (path.empty()) return "-";
  std::ifstream in(path, std::ios::binary);
  if (!in) return "unreadable";  // its reader names the file and the reason
  std::uint64_t h = 1469598103934665603ull;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ull;
    }
  }
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
  return text;
}

}  // namespace endoproto
