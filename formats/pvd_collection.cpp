#include "formats/pvd_collection.hpp"

#include <cmath>
#include <cstdio>

#include "formats/error.hpp"
#include "formats/file_io.hpp"

namespace endoproto {

void write_pvd_collection(const std::filesystem::path& path, const std::vector<PvdDataSet>& datasets) {
  const std::string where = path.string();
  std::string xml = "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n";
  for (std::size_t i = 0; i < datasets.size(); ++i) {
    const PvdDataSet& d = datasets[i];
    const std::string field = "datasets[" + std::to_string(i) + "]";
    if (!std::isfinite(d.time_s)) fail(where, field + ".time_s", "not finite");
    if (d.part < 0) fail(where, field + ".part", "negative");
    if (d.file.find_first_of("<>&\"") != std::string::npos) fail(where, field + ".file", "holds < > & or \"");
    char time[32];
    std::snprintf(time, sizeof time, "%.17g", d.time_s);
    xml += "    <DataSet timestep=\"";
    xml += time;
    xml += "\" part=\"" + std::to_string(d.part) + "\" file=\"" + d.file + "\"/>\n";
  }
  xml += "  </Collection>\n</VTKFile>\n";
  write_file_atomic(path, xml);
}

}  // namespace endoproto
