// The project frame. Every point, grid origin and direction inside endoproto is in LPS
// (DICOM/ITK: +x towards the patient's Left, +y Posterior, +z Superior), in millimetres.
// Readers convert into LPS; writers convert out of it where a user asks for RAS.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>

namespace endoproto {

enum class Frame { LPS, RAS };

// LPS <-> RAS is a flip of x and y; the map is its own inverse.
inline Eigen::Vector3d convert_point(const Eigen::Vector3d& p, Frame from, Frame to) {
  if (from == to) return p;
  return {-p.x(), -p.y(), p.z()};
}

// The same flip applied to directions (tangents, normals, direction-matrix columns).
inline Eigen::Vector3d convert_vector(const Eigen::Vector3d& v, Frame from, Frame to) {
  return convert_point(v, from, to);
}

inline const char* frame_name(Frame f) { return f == Frame::LPS ? "LPS" : "RAS"; }

// "lps"/"LPS" or "ras"/"RAS"; nullopt otherwise.
std::optional<Frame> parse_frame(std::string_view text);

}  // namespace endoproto
