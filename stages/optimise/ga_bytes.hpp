// Raw bytes of the genetic algorithm's values, for the files and messages that must carry them
// exactly: a checkpoint (stages/optimise/checkpoint_file.hpp) and the evaluations an MPI run
// sends between processes (stages/optimise/mpi_evaluator.hpp). Numbers are the host's own
// little-endian bytes (a double keeps its every bit, NaN figures included); counts are 64-bit.
// Both ends must be the same build on the same architecture, which a checkpoint's header and an
// MPI run's fingerprint check.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "stages/optimise/genetic_algorithm.hpp"

namespace endoproto {

class ByteWriter {
 public:
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  template <class T>
  void put_vector(const std::vector<T>& v) {
    put<std::uint64_t>(v.size());
    if (!v.empty()) out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void put_string(std::string_view s) {
    put<std::uint64_t>(s.size());
    out_.append(s);
  }
  void put(const Genome& g);
  void put(const Evaluation& e);
  void put(const Individual& i);
  void put(const GenerationRecord& r);

  const std::string& bytes() const { return out_; }
  std::string take() { return std::move(out_); }

 private:
  std::string out_;
};

// Reads what ByteWriter wrote. Every count is checked against the bytes left before anything is
// allocated; a short or malformed input throws FormatError(where, field, ...).
class ByteReader {
 public:
  ByteReader(std::string_view bytes, std::string where) : in_(bytes), where_(std::move(where)) {}
  template <class T>
  T get(std::string_view field) {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T), field);
    T v;
    std::memcpy(&v, in_.data() + at_, sizeof v);
    at_ += sizeof v;
    return v;
  }
  template <class T>
  std::vector<T> get_vector(std::string_view field) {
    const std::uint64_t n = get<std::uint64_t>(field);
    if (n > (in_.size() - at_) / sizeof(T)) short_input(field);
    std::vector<T> v(static_cast<std::size_t>(n));
    if (n > 0) std::memcpy(v.data(), in_.data() + at_, static_cast<std::size_t>(n) * sizeof(T));
    at_ += static_cast<std::size_t>(n) * sizeof(T);
    return v;
  }
  std::string get_string(std::string_view field);
  Genome get_genome(std::string_view field);
  Evaluation get_evaluation(std::string_view field);
  Individual get_individual(std::string_view field);
  GenerationRecord get_record(std::string_view field);

  std::size_t left() const { return in_.size() - at_; }
  const std::string& where() const { return where_; }

 private:
  void need(std::size_t n, std::string_view field) {
    if (n > in_.size() - at_) short_input(field);
  }
  [[noreturn]] void short_input(std::string_view field) const;

  std::string_view in_;
  std::size_t at_ = 0;
  std::string where_;
};

}  // namespace endoproto
