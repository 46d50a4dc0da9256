#include "stages/optimise/ga_bytes.hpp"

#include "formats/error.hpp"

namespace endoproto {

void ByteWriter::put(const Genome& g) {
  put_vector(g.bits);
  put_vector(g.integers);
  put_vector(g.reals);
}

void ByteWriter::put(const Evaluation& e) {
  put(e.fitness);
  put_vector(e.figures);
}

void ByteWriter::put(const Individual& i) {
  put(i.genome);
  put(i.evaluation);
}

void ByteWriter::put(const GenerationRecord& r) {
  put<std::int64_t>(r.generation);
  put(r.best);
  put(r.mean);
  put(r.worst);
  put(r.diversity);
  put<std::int64_t>(r.evaluations);
  put(r.wall_time_s);
}

void ByteReader::short_input(std::string_view field) const {
  fail(where_, field, "ends early or holds a count beyond its size: not written by this build, or damaged");
}

std::string ByteReader::get_string(std::string_view field) {
  const std::vector<char> v = get_vector<char>(field);
  return std::string(v.begin(), v.end());
}

Genome ByteReader::get_genome(std::string_view field) {
  Genome g;
  g.bits = get_vector<std::uint8_t>(field);
  g.integers = get_vector<long>(field);
  g.reals = get_vector<double>(field);
  return g;
}

Evaluation ByteReader::get_evaluation(std::string_view field) {
  Evaluation e;
  e.fitness = get<double>(field);
  e.figures = get_vector<double>(field);
  return e;
}

Individual ByteReader::get_individual(std::string_view field) {
  Individual i;
  i.genome = get_genome(field);
  i.evaluation = get_evaluation(field);
  return i;
}

GenerationRecord ByteReader::get_record(std::string_view field) {
  GenerationRecord r;
  r.generation = static_cast<int>(get<std::int64_t>(field));
  r.best = get<double>(field);
  r.mean = get<double>(field);
  r.worst = get<double>(field);
  r.diversity = get<double>(field);
  r.evaluations = static_cast<long>(get<std::int64_t>(field));
  r.wall_time_s = get<double>(field);
  return r;
}

}  // namespace endoproto
