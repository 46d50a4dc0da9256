#include "stages/convert/convert.hpp"

#include <sstream>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/error.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/volume_io/volume_io.hpp"

namespace endoproto {

ConvertResult convert_file(const std::filesystem::path& input, const std::filesystem::path& output,
                           const ConvertOptions& options) {
  ConvertResult result;
  result.kind = detect_artefact_kind(input);
  const ArtefactKind out_kind = detect_artefact_kind(output, /*for_writing=*/true);
  const bool out_is_vtp = output.extension() == ".vtp" || output.extension() == ".VTP";
  if (result.kind == ArtefactKind::Unknown)
    fail(input.string(), "extension", "cannot tell which artefact this file holds");
  if (!(out_kind == result.kind || (out_is_vtp && result.kind != ArtefactKind::Volume)))
    fail(output.string(), "extension",
         std::string("cannot hold a ") + artefact_kind_name(result.kind));

  std::ostringstream summary;
  switch (result.kind) {
    case ArtefactKind::Volume: {
      VolumeReadOptions ro;
      ro.dicom_series = options.dicom_series;
      const Volume v = read_volume(input, ro);
      write_volume(output, v);
      const auto& s = v.geometry.size;
      summary << "volume " << s[0] << "x" << s[1] << "x" << s[2] << " " << pixel_type_name(v.pixel_type());
      break;
    }
    case ArtefactKind::Mesh: {
      MeshReadOptions ro;
      ro.file_frame = options.input_frame;
      const SurfaceMesh m = read_mesh(input, ro);
      MeshWriteOptions wo;
      wo.file_frame = options.output_frame;
      write_mesh(output, m, wo);
      summary << "mesh " << m.vertices.size() << " vertices, " << m.faces.size() << " triangles";
      break;
    }
    case ArtefactKind::Centreline: {
      CentrelineReadOptions ro;
      ro.file_frame = options.input_frame;
      const Centreline c = read_centreline(input, ro);
      CentrelineWriteOptions wo;
      wo.file_frame = options.output_frame;
      write_centreline(output, c, wo);
      summary << "centreline " << c.branches.size() << " branches, " << c.point_count() << " points";
      break;
    }
    default:
      fail(input.string(), "extension",
           std::string("a ") + artefact_kind_name(result.kind) + " has no other encoding to convert to");
  }
  summary << ": " << input.string() << " -> " << output.string();
  result.summary = summary.str();
  return result;
}

}  // namespace endoproto
