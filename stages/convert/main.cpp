// endoproto-convert IN OUT: converts a volume, mesh or centreline between encodings.
#include <iostream>

#include "stages/common/cli_main.hpp"
#include "stages/convert/convert.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "Convert a volume (.mha .mhd .nrrd .nhdr .nii .nii.gz, slice folder or glob, DICOM folder or .dcm file), "
      "mesh (.vtp .stl .ply .obj .vtk) or centreline (.vtp .csv .json .mrk.json) to another "
      "encoding, chosen by the output extension. Points are LPS mm inside endoproto.",
      "endoproto-convert"};
  endoproto::cli::CommonFlags common;
  endoproto::cli::add_common_flags(app, common);
  std::string input, output, frame = "lps", input_frame = "lps";
  app.add_option("input", input, "Input file, folder or glob")->required();
  app.add_option("output", output, "Output file")->required();
  app.add_option("--frame", frame, "Frame of the output's point coordinates (meshes, centrelines)")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  app.add_option("--input-frame", input_frame,
                 "Frame of the input's coordinates when the file carries no frame tag "
                 "(VMTK and most vascular tools write RAS)")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  std::string series;
  endoproto::cli::add_series_flag(app, series);

  return endoproto::cli::run(app, argc, argv, [&] {
    endoproto::ConvertOptions options;
    options.output_frame = *endoproto::parse_frame(frame);
    options.input_frame = *endoproto::parse_frame(input_frame);
    options.dicom_series = series;
    const auto result = endoproto::convert_file(input, output, options);
    if (!common.quiet) std::cout << result.summary << "\n";
    return 0;
  });
}
