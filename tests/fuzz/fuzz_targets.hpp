// The readers under fuzzing, and the contract every one of them must keep on any input bytes:
//   - it returns a valid artefact (the artefact's own validate_* accepts it, and what the reader
//     promises on top, such as every PolyData index in range, holds), or
//   - it throws FormatError whose one-line message names the file it was given.
// Anything else (another exception type, an error that does not name the file, an invalid
// result) is a broken contract. Crashes, memory errors and undefined behaviour are the
// sanitizers' to report.
//
// Header-only, so that the libFuzzer harnesses (tests/fuzz/fuzz_*.cpp) and the regression test
// (tests/formats/test_fuzz_regressions.cpp) run exactly the same code on an input.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/error.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/points_io.hpp"
#include "formats/slicer_segmentation.hpp"
#include "formats/trajectory_io.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "formats/vtk/polydata.hpp"

namespace endoproto::fuzz {

namespace fs = std::filesystem;

// The reader broke its contract on this input (see the top of this file).
class ContractBroken : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

struct Outcome {
  bool accepted = false;
  std::string error;  // FormatError message when refused
};

// Names of every target, one libFuzzer harness each (tests/fuzz/fuzz_<name>.cpp) and one seed
// corpus folder each (tests/fuzz/corpus/<name>/).
inline const std::vector<std::string>& target_names() {
  static const std::vector<std::string> names = {
      "metaimage",      "nifti",          "nrrd",           "slices",       "dicom",
      "stl",            "ply",            "obj",            "vtp",          "vtp_mesh",
      "vtp_centreline", "centreline_csv", "centreline_json", "centreline_mrk", "chain_design",
      "trajectory_csv", "points_mrk",     "points_csv",     "seg_nrrd"};
  return names;
}

// Harnesses over a parser that reads no file, each with its own contract header and its seeds
// checked by its area's tests: client_message (the navigation session's client messages,
// tests/fuzz/client_message_contract.hpp, tests/navigate/test_messages.cpp).
inline const std::vector<std::string>& message_harness_names() {
  static const std::vector<std::string> names = {"client_message"};
  return names;
}

// One scratch folder per process, on tmpfs when there is one: the harness writes each input to
// a file there, because the readers read files (and the slice and DICOM readers read folders).
class Scratch {
 public:
  Scratch() {
    std::error_code ec;
    const fs::path shm = "/dev/shm";
    const fs::path base = fs::is_directory(shm, ec) && ::access(shm.c_str(), W_OK) == 0 ? shm : fs::temp_directory_path();
    root_ = base / ("endoproto-fuzz-" + std::to_string(::getpid()));
    fs::remove_all(root_, ec);
    fs::create_directories(root_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(root_, ec);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  const fs::path& root() const { return root_; }

 private:
  fs::path root_;
};

inline const Scratch& scratch() {
  static const Scratch s;
  return s;
}

inline void write_input(const fs::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error("cannot write fuzz input " + path.string());
}

// A folder holding exactly one file, `name`, with `bytes` (for the folder readers).
inline fs::path one_file_folder(const std::string& folder, const std::string& name, std::string_view bytes) {
  const fs::path dir = scratch().root() / folder;
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  write_input(dir / name, bytes);
  return dir;
}

inline bool starts_with_bytes(std::string_view bytes, std::string_view magic) {
  return bytes.substr(0, magic.size()) == magic;
}

inline void check_polydata(const vtk::PolyData& p) {
  const auto n = static_cast<std::int64_t>(p.points.size());
  for (const auto* cells : {&p.polys, &p.lines})
    for (const auto& cell : *cells)
      for (const std::int64_t i : cell)
        if (i < 0 || i >= n) throw ContractBroken("read_vtp returned a cell index " + std::to_string(i) + " out of range");
  for (const auto* arrays : {&p.point_data, &p.cell_data, &p.field_data})
    for (const auto& [name, a] : *arrays)
      if (a.components < 1 || a.values.size() % static_cast<std::size_t>(a.components) != 0)
        throw ContractBroken("read_vtp returned array '" + name + "' with " + std::to_string(a.values.size()) +
                             " values of " + std::to_string(a.components) + " components");
}

// Runs the harness's own checks of what a reader returned: their FormatError is a broken
// contract. It is told apart from the reader's errors here, where it is raised, and not by its
// text or its `where`: an input may hold any word (libFuzzer learns the harness's strings and
// inserts them), and a reader's error quotes its input.
template <class Check>
void check_result(const Check& check) {
  try {
    check();
  } catch (const FormatError& e) {
    throw ContractBroken(std::string("reader returned an invalid result: ") + e.what());
  }
}

inline void check_volume(const Volume& v) {
  check_result([&] { validate_volume(v, "fuzz"); });
}

// Runs the named reader on `bytes`; the file (or folder) it reads is named after the target.
inline void read_as(const std::string& target, std::string_view bytes, fs::path& named) {
  const fs::path& dir = scratch().root();
  if (target == "metaimage") {
    named = dir / "input.mha";
    write_input(named, bytes);
    check_volume(read_metaimage(named));
  } else if (target == "nifti") {
    // The reader detects gzip from the bytes; the name follows them as a user's file would.
    named = dir / (starts_with_bytes(bytes, "\x1f\x8b") ? "input.nii.gz" : "input.nii");
    write_input(named, bytes);
    check_volume(read_nifti(named));
  } else if (target == "nrrd") {
    named = dir / "input.nrrd";
    write_input(named, bytes);
    check_volume(read_nrrd(named));
  } else if (target == "slices") {
    const bool png = starts_with_bytes(bytes, "\x89PNG");
    named = one_file_folder("slices", png ? "slice_0000.png" : "slice_0000.tif", bytes);
    check_volume(read_slice_stack(named));
  } else if (target == "dicom") {
    named = one_file_folder("dicom", "slice_0000.dcm", bytes);
    check_volume(read_dicom_series(named));
  } else if (target == "stl" || target == "ply" || target == "obj" || target == "vtp_mesh") {
    named = dir / (target == "vtp_mesh" ? std::string("input.vtp") : "input." + target);
    write_input(named, bytes);
    const SurfaceMesh mesh = read_mesh(named);
    check_result([&] { validate_mesh(mesh, "fuzz"); });
  } else if (target == "vtp") {
    named = dir / "input.vtp";
    write_input(named, bytes);
    check_polydata(vtk::read_vtp(named));
  } else if (target == "vtp_centreline" || target == "centreline_csv" || target == "centreline_json" ||
             target == "centreline_mrk") {
    const char* ext = target == "vtp_centreline" ? ".vtp" : target == "centreline_csv" ? ".csv"
                      : target == "centreline_json" ? ".json" : ".mrk.json";
    named = dir / (std::string("input") + ext);
    write_input(named, bytes);
    const Centreline centreline = read_centreline(named);
    check_result([&] { validate_centreline(centreline, "fuzz"); });
  } else if (target == "chain_design") {
    named = dir / "design.json";
    write_input(named, bytes);
    const ChainDesign d = read_chain_design(named);
    check_result([&] {
      validate_chain_design(d, "fuzz");
      // The writer's text must read back as the same design: what is accepted can be saved.
      if (!(parse_chain_design(to_json_text(d), "fuzz-round-trip") == d))
        throw ContractBroken("chain design does not round-trip through to_json_text");
    });
  } else if (target == "trajectory_csv") {
    named = dir / "trajectory.csv";
    write_input(named, bytes);
    const ChainTrajectory trajectory = read_trajectory_csv(named);
    check_result([&] { validate_trajectory(trajectory, "fuzz"); });
  } else if (target == "points_mrk" || target == "points_csv") {
    named = dir / (target == "points_mrk" ? "points.mrk.json" : "points.csv");
    write_input(named, bytes);
    const std::vector<Eigen::Vector3d> points = read_points(named);
    if (points.empty()) throw ContractBroken("read_points returned no point");
    for (const auto& p : points)
      if (!p.allFinite()) throw ContractBroken("read_points returned a non-finite point");
  } else if (target == "seg_nrrd") {
    named = dir / "input.seg.nrrd";
    write_input(named, bytes);
    const LabelSegmentation s = read_slicer_segmentation(named);
    for (const Volume& layer : s.layers) check_volume(layer);
    for (const SegmentInfo& seg : s.segments)
      if (seg.layer < 0 || seg.layer >= static_cast<int>(s.layers.size()) || seg.name.empty())
        throw ContractBroken("read_slicer_segmentation returned segment '" + seg.name + "' on layer " +
                             std::to_string(seg.layer) + " of " + std::to_string(s.layers.size()));
  } else {
    throw std::invalid_argument("unknown fuzz target '" + target + "'");
  }
}

// Runs one input; throws ContractBroken when the reader breaks the contract.
inline Outcome run_target(const std::string& target, std::string_view bytes) {
  fs::path named;
  try {
    read_as(target, bytes, named);
    return {true, {}};
  } catch (const ContractBroken&) {
    throw;
  } catch (const FormatError& e) {
    const std::string message = e.what();
    // Readers name the file (or the folder of a folder reader, or a file in it).
    const std::string name = named.string();
    if (name.empty() || message.find(name) == std::string::npos)
      throw ContractBroken("error does not name the file '" + name + "': " + message);
    if (message.find('\n') != std::string::npos) throw ContractBroken("error is not one line: " + message);
    return {false, message};
  } catch (const std::exception& e) {
    throw ContractBroken(std::string("reader threw a non-FormatError exception: ") + e.what());
  } catch (...) {
    throw ContractBroken("reader threw a non-standard exception");
  }
}

// libFuzzer entry: a broken contract becomes a crash, so that libFuzzer saves the input.
inline int fuzz_one(const char* target, const std::uint8_t* data, std::size_t size) {
  try {
    run_target(target, std::string_view(reinterpret_cast<const char*>(data), size));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz target %s: %s\n", target, e.what());
    std::fflush(stderr);
    __builtin_trap();
  }
  return 0;
}

}  // namespace endoproto::fuzz
