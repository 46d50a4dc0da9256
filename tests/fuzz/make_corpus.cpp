// Writes the seed corpus of the fuzz harnesses: small valid files of every encoding and variant
// the readers know, so that the fuzzer starts from inputs that reach deep into each reader.
// Files come from the project's writers, from GDCM (DICOM, written element by element) and
// OpenCV (PNG/TIFF), and from hand-written text for the variants our writers never produce
// (big-endian PLY, OBJ polygons with negative indices, NRRD ascii and big-endian data, ...).
//
//   fuzz_make_corpus OUT_FOLDER      writes OUT_FOLDER/<harness>/<seed>
// The committed corpus (tests/fuzz/corpus/) is this output plus tests/fuzz/make_corpus.py's.
#include <gdcmDataElement.h>
#include <gdcmDataSet.h>
#include <gdcmFile.h>
#include <gdcmImageChangeTransferSyntax.h>
#include <gdcmImageReader.h>
#include <gdcmImageWriter.h>
#include <gdcmTag.h>
#include <gdcmTransferSyntax.h>
#include <gdcmVR.h>
#include <gdcmWriter.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/file_io.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/trajectory_io.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "formats/vtk/polydata.hpp"
#include "formats/zlib_codec.hpp"
#include "tests/support/dicom_elements.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

namespace {

fs::path g_out;

fs::path seed(const std::string& harness, const std::string& name) {
  fs::create_directories(g_out / harness);
  return g_out / harness / name;
}

void text_seed(const std::string& harness, const std::string& name, const std::string& bytes) {
  write_file_atomic(seed(harness, name), bytes);
}

// A small rotated, anisotropic grid: every geometry field carries a non-trivial value.
ImageGeometry small_geometry(std::int64_t nx = 4, std::int64_t ny = 3, std::int64_t nz = 2) {
  ImageGeometry g;
  g.size = {nx, ny, nz};
  g.spacing_mm = {0.5, 0.75, 1.5};
  g.origin_mm = {-10.25, 4.5, 7.0};
  g.direction = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 2).normalized()).toRotationMatrix();
  return g;
}

Volume ramp(PixelType type, const ImageGeometry& g = small_geometry()) {
  Volume v = make_volume(g, type);
  std::visit(
      [](auto& x) {
        for (size_t n = 0; n < x.size(); ++n) x[n] = static_cast<std::decay_t<decltype(x[0])>>(n * 7 % 100);
      },
      v.voxels);
  return v;
}

void volume_seeds() {
  const struct { PixelType type; const char* name; } types[] = {
      {PixelType::UInt8, "uint8"}, {PixelType::Int16, "int16"}, {PixelType::UInt16, "uint16"}, {PixelType::Float32, "float32"}};
  for (const auto& t : types) {
    const Volume v = ramp(t.type);
    write_metaimage(seed("metaimage", std::string(t.name) + "-raw.mha"), v, false);
    write_metaimage(seed("metaimage", std::string(t.name) + "-zlib.mha"), v, true);
    write_nrrd(seed("nrrd", std::string(t.name) + "-raw.nrrd"), v, false);
    write_nrrd(seed("nrrd", std::string(t.name) + "-gzip.nrrd"), v, true);
    write_nifti(seed("nifti", std::string(t.name) + ".nii"), v);
    write_nifti(seed("nifti", std::string(t.name) + ".nii.gz"), v);
  }
  // Variants our writers do not produce.
  text_seed("metaimage", "big-endian-int32.mha",
            "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = True\n"
            "CompressedData = False\nTransformMatrix = 1 0 0 0 0 1 0 -1 0\nOffset = 1 2 3\n"
            "ElementSpacing = 0.5 0.5 2\nDimSize = 2 2 1\nAnatomicalOrientation = RSA\n"
            "ElementType = MET_INT\nElementDataFile = LOCAL\n" +
                std::string("\0\0\0\1\0\0\0\2\xff\xff\xff\xfd\0\0\0\4", 16));
  text_seed("metaimage", "2d-double.mha",
            "ObjectType = Image\nNDims = 2\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
            "ElementSpacing = 0.7 0.9\nDimSize = 1 2\nElementType = MET_DOUBLE\nElementDataFile = LOCAL\n" +
                std::string("\0\0\0\0\0\0\xf0\x3f\0\0\0\0\0\0\0\xc0", 16));
  text_seed("nrrd", "ascii-ras.nrrd",
            "NRRD0004\n# ascii data, RAS space\ntype: short\ndimension: 3\nspace: right-anterior-superior\n"
            "sizes: 2 2 2\nspace directions: (0.5,0,0) (0,0.5,0) (0,0,1.25)\nspace origin: (10,-20,30)\n"
            "kinds: domain domain domain\nendian: little\nencoding: ascii\n\n1 -2 3 -4\n5 -6 7 -32768\n");
  text_seed("nrrd", "big-endian-float.nrrd",
            "NRRD0005\ntype: float\ndimension: 3\nspace: left-posterior-superior\nsizes: 1 1 2\n"
            "space directions: (0,1,0) (1,0,0) (0,0,-2)\nendian: big\nencoding: raw\n\n" +
                std::string("\x3f\x80\0\0\xc0\x00\0\0", 8));
  text_seed("nrrd", "spacings-uchar.nrrd",
            "NRRD0001\ntype: unsigned char\ndimension: 3\nsizes: 2 1 1\nspacings: 0.25 0.5 1\nencoding: raw\n\n\x01\x02");
}

cv::Mat grey_image(int type, int rows = 3, int cols = 5) {
  cv::Mat m(rows, cols, type);
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i) {
      const double v = 11.0 * i + 37.0 * j;
      switch (type) {
        case CV_8UC1: m.at<std::uint8_t>(j, i) = static_cast<std::uint8_t>(v); break;
        case CV_16UC1: m.at<std::uint16_t>(j, i) = static_cast<std::uint16_t>(v * 300); break;
        case CV_16SC1: m.at<std::int16_t>(j, i) = static_cast<std::int16_t>(v * 100 - 5000); break;
        case CV_32FC1: m.at<float>(j, i) = static_cast<float>(v * 0.5 - 3.25); break;
        default: break;
      }
    }
  return m;
}

void image_seed(const std::string& name, const cv::Mat& m) {
  if (!cv::imwrite(seed("slices", name).string(), m)) throw std::runtime_error("cannot write " + name);
}

void slice_seeds() {
  image_seed("u8.png", grey_image(CV_8UC1));
  image_seed("u16.png", grey_image(CV_16UC1));
  image_seed("u8.tif", grey_image(CV_8UC1));
  image_seed("u16.tif", grey_image(CV_16UC1));
  image_seed("s16.tif", grey_image(CV_16SC1));
  image_seed("f32.tif", grey_image(CV_32FC1));
  cv::Mat rgb;
  const cv::Mat grey = grey_image(CV_8UC1);
  cv::merge(std::vector<cv::Mat>{grey, grey, grey}, rgb);
  image_seed("grey-as-rgb.png", rgb);
  const std::vector<cv::Mat> pages = {grey_image(CV_16UC1), grey_image(CV_16UC1) * 2};
  if (!cv::imwritemulti(seed("slices", "two-pages.tif").string(), pages))
    throw std::runtime_error("cannot write two-pages.tif");
}

void put(gdcm::DataSet& ds, std::uint16_t group, std::uint16_t element, gdcm::VR vr, std::string value) {
  if (value.size() % 2) value += (vr == gdcm::VR::UI ? '\0' : ' ');  // DICOM values have even length
  gdcm::DataElement de(gdcm::Tag(group, element));
  de.SetVR(vr);
  de.SetByteValue(value.data(), static_cast<std::uint32_t>(value.size()));
  ds.Insert(de);
}

void put_us(gdcm::DataSet& ds, std::uint16_t group, std::uint16_t element, int value) {
  const std::uint16_t v = static_cast<std::uint16_t>(value);
  const char bytes[2] = {static_cast<char>(v & 0xff), static_cast<char>(v >> 8)};
  gdcm::DataElement de(gdcm::Tag(group, element));
  de.SetVR(gdcm::VR::US);
  de.SetByteValue(bytes, 2);
  ds.Insert(de);
}

struct DicomSpec {
  int bits = 16;
  int pixel_representation = 0;
  bool implicit_vr = false;
  std::string slope, intercept;
};

void dicom_seed(const std::string& name, const DicomSpec& s) {
  constexpr int rows = 3, columns = 4;
  gdcm::Writer w;
  gdcm::File& file = w.GetFile();
  file.GetHeader().SetDataSetTransferSyntax(s.implicit_vr ? gdcm::TransferSyntax::ImplicitVRLittleEndian
                                                          : gdcm::TransferSyntax::ExplicitVRLittleEndian);
  gdcm::DataSet& ds = file.GetDataSet();
  put(ds, 0x0008, 0x0016, gdcm::VR::UI, "1.2.840.10008.5.1.4.1.1.4");  // MR Image Storage
  put(ds, 0x0008, 0x0018, gdcm::VR::UI, "1.2.826.0.1.3680043.2.1125.88.2.1");
  put(ds, 0x0008, 0x0060, gdcm::VR::CS, "MR");
  put(ds, 0x0018, 0x0050, gdcm::VR::DS, "1.5");
  put(ds, 0x0020, 0x000d, gdcm::VR::UI, "1.2.826.0.1.3680043.2.1125.88.3");
  put(ds, 0x0020, 0x000e, gdcm::VR::UI, "1.2.826.0.1.3680043.2.1125.88.1");
  put(ds, 0x0020, 0x0013, gdcm::VR::IS, "1");
  put(ds, 0x0020, 0x0032, gdcm::VR::DS, "-102.5\\37.25\\12");
  put(ds, 0x0020, 0x0037, gdcm::VR::DS, "0.6\\0.8\\0\\-0.48\\0.36\\0.8");
  put_us(ds, 0x0028, 0x0002, 1);
  put(ds, 0x0028, 0x0004, gdcm::VR::CS, "MONOCHROME2");
  put_us(ds, 0x0028, 0x0010, rows);
  put_us(ds, 0x0028, 0x0011, columns);
  put(ds, 0x0028, 0x0030, gdcm::VR::DS, "0.7\\0.9");
  put_us(ds, 0x0028, 0x0100, s.bits);
  put_us(ds, 0x0028, 0x0101, s.bits);
  put_us(ds, 0x0028, 0x0102, s.bits - 1);
  put_us(ds, 0x0028, 0x0103, s.pixel_representation);
  if (!s.intercept.empty()) put(ds, 0x0028, 0x1052, gdcm::VR::DS, s.intercept);
  if (!s.slope.empty()) put(ds, 0x0028, 0x1053, gdcm::VR::DS, s.slope);
  std::string pixels;
  for (int n = 0; n < rows * columns; ++n) {
    pixels += static_cast<char>(n * 23);
    if (s.bits == 16) pixels += static_cast<char>(n * 5 - 20);
  }
  gdcm::DataElement pd(gdcm::Tag(0x7fe0, 0x0010));
  pd.SetVR(s.bits == 16 ? gdcm::VR::OW : gdcm::VR::OB);
  pd.SetByteValue(pixels.data(), static_cast<std::uint32_t>(pixels.size()));
  ds.Insert(pd);
  const fs::path path = seed("dicom", name);
  w.SetFileName(path.c_str());
  if (!w.Write()) throw std::runtime_error("cannot write " + path.string());
}

using endoproto::testing::dicom_sequence;

// An enhanced MR of 3 frames of 3 x 4, its geometry in the functional groups (frames written out
// of order along the normal), and the same file RLE-compressed: they reach the multi-frame reader.
void multiframe_seeds() {
  constexpr int rows = 3, columns = 4, frames = 3;
  gdcm::Writer w;
  gdcm::File& file = w.GetFile();
  file.GetHeader().SetDataSetTransferSyntax(gdcm::TransferSyntax::ExplicitVRLittleEndian);
  gdcm::DataSet& ds = file.GetDataSet();
  put(ds, 0x0008, 0x0016, gdcm::VR::UI, "1.2.840.10008.5.1.4.1.1.4.1");  // Enhanced MR Image Storage
  put(ds, 0x0008, 0x0018, gdcm::VR::UI, "1.2.826.0.1.3680043.2.1125.88.2.9");
  put(ds, 0x0008, 0x0060, gdcm::VR::CS, "MR");
  put(ds, 0x0020, 0x000d, gdcm::VR::UI, "1.2.826.0.1.3680043.2.1125.88.3");
  put(ds, 0x0020, 0x000e, gdcm::VR::UI, "1.2.826.0.1.3680043.2.1125.88.9");
  put_us(ds, 0x0028, 0x0002, 1);
  put(ds, 0x0028, 0x0004, gdcm::VR::CS, "MONOCHROME2");
  put(ds, 0x0028, 0x0008, gdcm::VR::IS, std::to_string(frames));
  put_us(ds, 0x0028, 0x0010, rows);
  put_us(ds, 0x0028, 0x0011, columns);
  put_us(ds, 0x0028, 0x0100, 16);
  put_us(ds, 0x0028, 0x0101, 12);
  put_us(ds, 0x0028, 0x0102, 11);
  put_us(ds, 0x0028, 0x0103, 0);
  gdcm::DataSet orientation, measures, rescale, shared;
  put(orientation, 0x0020, 0x0037, gdcm::VR::DS, "0.6\\0.8\\0\\-0.48\\0.36\\0.8");
  put(measures, 0x0028, 0x0030, gdcm::VR::DS, "0.7\\0.9");
  put(measures, 0x0018, 0x0050, gdcm::VR::DS, "1.5");
  put(rescale, 0x0028, 0x1052, gdcm::VR::DS, "-1024");
  put(rescale, 0x0028, 0x1053, gdcm::VR::DS, "0.5");
  shared.Insert(dicom_sequence(0x0020, 0x9116, {orientation}));
  shared.Insert(dicom_sequence(0x0028, 0x9110, {measures}));
  shared.Insert(dicom_sequence(0x0028, 0x9145, {rescale}));
  ds.Insert(dicom_sequence(0x5200, 0x9229, {shared}));
  std::vector<gdcm::DataSet> per_frame(frames);
  const char* positions[frames] = {"-101.54\\36.53\\12.9", "-102.5\\37.25\\12", "-100.58\\35.81\\13.8"};
  for (int n = 0; n < frames; ++n) {
    gdcm::DataSet position;
    put(position, 0x0020, 0x0032, gdcm::VR::DS, positions[n]);
    per_frame[n].Insert(dicom_sequence(0x0020, 0x9113, {position}));
  }
  ds.Insert(dicom_sequence(0x5200, 0x9230, per_frame));
  std::string pixels;
  for (int n = 0; n < rows * columns * frames; ++n) {
    pixels += static_cast<char>(n * 23);
    pixels += static_cast<char>((n * 5) & 0x0f);
  }
  gdcm::DataElement pd(gdcm::Tag(0x7fe0, 0x0010));
  pd.SetVR(gdcm::VR::OW);
  pd.SetByteValue(pixels.data(), static_cast<std::uint32_t>(pixels.size()));
  ds.Insert(pd);
  const fs::path path = seed("dicom", "enhanced-mr.dcm");
  w.SetFileName(path.c_str());
  if (!w.Write()) throw std::runtime_error("cannot write " + path.string());

  gdcm::ImageReader reader;
  reader.SetFileName(path.c_str());
  gdcm::ImageChangeTransferSyntax change;
  change.SetTransferSyntax(gdcm::TransferSyntax::RLELossless);
  if (!reader.Read()) throw std::runtime_error("cannot read " + path.string());
  change.SetInput(reader.GetImage());
  if (!change.Change()) throw std::runtime_error("cannot RLE-compress " + path.string());
  gdcm::ImageWriter rle;
  rle.SetFile(reader.GetFile());
  rle.SetImage(change.GetOutput());
  const fs::path rle_path = seed("dicom", "enhanced-mr-rle.dcm");
  rle.SetFileName(rle_path.c_str());
  if (!rle.Write()) throw std::runtime_error("cannot write " + rle_path.string());
}

void dicom_seeds() {
  multiframe_seeds();
  dicom_seed("u16-explicit.dcm", {});
  dicom_seed("s16-implicit.dcm", {16, 1, true, "", ""});
  dicom_seed("u8.dcm", {8, 0, false, "", ""});
  dicom_seed("rescaled.dcm", {16, 1, false, "0.5", "-1024"});
}

// A tetrahedron with outward winding: the smallest closed surface.
SurfaceMesh tetrahedron() {
  SurfaceMesh m;
  m.vertices = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {0, 0, 10}};
  m.faces = {{{0, 2, 1}}, {{0, 1, 3}}, {{0, 3, 2}}, {{1, 2, 3}}};
  return m;
}

void mesh_seeds() {
  SurfaceMesh plain = tetrahedron();
  SurfaceMesh rich = tetrahedron();
  rich.face_labels = {0, 0, 1, 0};
  for (const auto& p : rich.vertices) rich.vertex_normals.push_back((p - Eigen::Vector3d(2.5, 2.5, 2.5)).normalized());
  for (const bool binary : {true, false}) {
    const std::string form = binary ? "binary" : "ascii";
    write_mesh(seed("stl", form + ".stl"), plain, {Frame::RAS, binary});
    write_mesh(seed("ply", form + ".ply"), rich, {Frame::LPS, binary});
    write_mesh(seed("vtp_mesh", form + ".vtp"), rich, {Frame::RAS, binary});
  }
  write_mesh(seed("obj", "normals.obj"), rich, {Frame::LPS, false});
  text_seed("stl", "untagged-ascii.stl",
            "solid tri\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n"
            "  endloop\n endfacet\nendsolid tri\n");
  std::string be = "ply\nformat binary_big_endian 1.0\ncomment SPACE=RAS\nelement vertex 3\nproperty float x\n"
                   "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                   "property int label\nend_header\n";
  const char be_vertices[] = "\0\0\0\0\0\0\0\0\0\0\0\0\x3f\x80\0\0\0\0\0\0\0\0\0\0\0\0\0\0\x3f\x80\0\0\0\0\0\0";
  be.append(be_vertices, 36);
  be.append("\x03\0\0\0\0\0\0\0\x01\0\0\0\x02\0\0\0\x01", 17);
  text_seed("ply", "big-endian.ply", be);
  text_seed("obj", "polygons.obj",
            "# SPACE=RAS\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
            "f 1/1/1 2/1/1 3/1/1 4/1/1\nf -4//1 -2//1 -1//1\ng part\nusemtl none\n");
}

void polydata_seeds() {
  vtk::PolyData p;
  p.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {2, 2, 2}};
  p.polys = {{0, 1, 2}, {0, 1, 3, 2}};
  p.lines = {{3, 4}, {0, 4, 1}};
  p.point_data["Radius"] = {1, {0.5, 0.75, 1.0, 1.25, 1.5}, "Float32"};
  p.point_data["Normals"] = {3, std::vector<double>(15, 0.5773502691896258), "Float64"};
  p.point_normals = "Normals";
  p.cell_data["Id"] = {1, {0, 1, 2, 3}, "Int32"};
  p.field_data["Scale"] = {2, {1.0, 2.0}, "Float64"};
  p.field_strings["SPACE"] = {"RAS"};
  using E = vtk::VtpWriteOptions::Encoding;
  vtk::write_vtp(seed("vtp", "ascii.vtp"), p, {E::Ascii, true});
  vtk::write_vtp(seed("vtp", "base64-uint32.vtp"), p, {E::Base64, false});
  vtk::write_vtp(seed("vtp", "zlib-uint64.vtp"), p, {E::Base64Zlib, true});
}

Centreline y_centreline() {
  Centreline c;
  const auto branch = [](std::vector<Eigen::Vector3d> pts, double r) {
    CentrelineBranch b;
    for (const auto& p : pts) {
      CentrelinePoint q;
      q.position_mm = p;
      q.radius_mm = r;
      b.points.push_back(q);
    }
    return b;
  };
  c.branches.push_back(branch({{0, 0, 0}, {0, 0, 5}, {0, 0, 10}}, 4.0));
  c.branches.push_back(branch({{0, 0, 10}, {3, 0, 14}, {6, 0, 18}}, 2.5));
  c.branches.push_back(branch({{0, 0, 10}, {-3, 0, 14}, {-6, 0, 18}}, 2.0));
  build_nodes(c);
  return c;
}

void centreline_seeds() {
  const Centreline c = y_centreline();
  write_centreline(seed("vtp_centreline", "y-ras.vtp"), c, {Frame::RAS});
  write_centreline(seed("centreline_csv", "y-lps.csv"), c, {Frame::LPS});
  write_centreline(seed("centreline_csv", "y-ras.csv"), c, {Frame::RAS});
  write_centreline(seed("centreline_json", "y.json"), c, {Frame::LPS});
  write_centreline(seed("centreline_mrk", "y.mrk.json"), c, {Frame::RAS});
  // A VMTK-style file: two overlapping polylines, MaximumInscribedSphereRadius, no SPACE tag.
  vtk::PolyData p;
  p.points = {{0, 0, 0}, {0, 0, 5}, {2, 0, 9}, {0, 0, 0}, {0, 0, 5}, {-2, 0, 9}};
  p.lines = {{0, 1, 2}, {3, 4, 5}};
  p.point_data["MaximumInscribedSphereRadius"] = {1, {3, 3, 2, 3, 3, 2}, "Float64"};
  vtk::write_vtp(seed("vtp_centreline", "vmtk-style.vtp"), p, false);
}

void design_seeds(const fs::path& source) {
  for (const char* name : {"default.json", "fig4-15-links.json"}) {
    const fs::path sample = source / "samples" / "designs" / name;
    if (fs::exists(sample)) write_chain_design(seed("chain_design", name), read_chain_design(sample));
  }
  ChainDesign d;
  d.name = "agents";
  d.links.lengths_mm = {4, 6, 8, 10, 12};
  d.joints.axis_pattern = AxisPattern::Explicit;
  d.joints.axes = {JointAxis::X, JointAxis::X, JointAxis::Y, JointAxis::Y, JointAxis::X};
  d.contact.model = ContactModel::HuntCrossley;
  d.controller.type = ControllerType::Agents;
  d.sma.wire_mass_mg = 3.5;
  write_chain_design(seed("chain_design", "agents.json"), d);
}

void trajectory_seeds() {
  ChainTrajectory t;
  t.links = 3;
  for (int s = 0; s < 4; ++s) {
    const double angles[3] = {s * 1.5, -s * 0.25, 0.125};
    const double forces[3] = {0.0, s * 0.01, 0.5};
    t.append(s * 0.01, s * 0.05, angles, forces);
  }
  write_trajectory_csv(seed("trajectory_csv", "three-links.csv"), t);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_make_corpus OUT_FOLDER\n";
    return 2;
  }
  g_out = argv[1];
  try {
    volume_seeds();
    slice_seeds();
    dicom_seeds();
    mesh_seeds();
    polydata_seeds();
    centreline_seeds();
    design_seeds(ENDOPROTO_SOURCE_DIR);
    trajectory_seeds();
  } catch (const std::exception& e) {
    std::cerr << "fuzz_make_corpus: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
