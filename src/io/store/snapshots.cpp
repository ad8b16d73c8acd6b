#include "store/snapshots.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <stdexcept>
#include <system_error>
#include <tuple>

#include "common/input_error.h"
#include "common/text_file.h"

namespace cofsweep::store {

namespace {

namespace fs = std::filesystem;

// Values as Float32, each in the shortest text that reads back to the same float.
void append_float(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, static_cast<float>(v));
  out.append(buf, r.ptr);
  out += ' ';
}

void append_integer(std::string& out, std::uint64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
  out += ' ';
}

std::string full_precision(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// Opens a DataArray element; the caller appends the values and closes it.
void open_array(std::string& out, const char* type, const char* name, int components) {
  out += "        <DataArray type=\"";
  out += type;
  out += '"';
  if (name != nullptr) {
    out += " Name=\"";
    out += name;
    out += '"';
  }
  if (components > 1) out += " NumberOfComponents=\"" + std::to_string(components) + '"';
  out += " format=\"ascii\">\n";
}

void close_array(std::string& out) {
  if (!out.empty() && out.back() == ' ') out.back() = '\n';
  out += "        </DataArray>\n";
}

std::string header(double time_s) {
  return "<?xml version=\"1.0\"?>\n"
         "<!-- written by cofsweep -->\n"
         "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
         "  <UnstructuredGrid>\n"
         "    <FieldData>\n"
         "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">" +
         full_precision(time_s) +
         "</DataArray>\n"
         "    </FieldData>\n";
}

const char* kFooter =
    "    </Piece>\n"
    "  </UnstructuredGrid>\n"
    "</VTKFile>\n";

// The offsets and types arrays of `cells` cells of `corners` points each, and the end of
// the Cells element (after its connectivity) and of the file.
void finish_cells(std::string& out, std::size_t cells, std::size_t corners, const char* vtk_type) {
  open_array(out, "Int64", "offsets", 1);
  for (std::size_t k = 0; k < cells; ++k) append_integer(out, corners * (k + 1));
  close_array(out);
  open_array(out, "UInt8", "types", 1);
  for (std::size_t k = 0; k < cells; ++k) (out += vtk_type) += ' ';
  close_array(out);
  out += "      </Cells>\n";
  out += kFooter;
}

std::string indexed_name(const char* stem, std::size_t k) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s_%03zu.vtu", stem, k);
  return buf;
}

std::string xml_escaped(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

std::string snapshot_folder(const std::string& archive_path) {
  fs::path p(archive_path);
  p.replace_extension();
  return p.string() + ".snapshots";
}

void prepare_snapshot_folder(const std::string& folder) {
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec || !fs::is_directory(folder)) {
    throw InputError(folder, 0, "cannot create the snapshot folder: " + (ec ? ec.message() : "not a folder"));
  }
}

std::string particles_vtu(const shear::SnapshotFrame& frame) {
  const shear::ParticlePacking& q = frame.particles;
  const std::size_t n = q.size();
  std::string out = header(frame.time_s());
  out.reserve(out.size() + 160 * n + 1024);
  out += "    <Piece NumberOfPoints=\"" + std::to_string(n) + "\" NumberOfCells=\"" + std::to_string(n) + "\">\n";
  out += "      <PointData Scalars=\"radius_m\" Vectors=\"velocity_m_s\">\n";
  open_array(out, "UInt32", "id", 1);
  for (std::size_t i = 0; i < n; ++i) append_integer(out, q.id[i]);
  close_array(out);
  open_array(out, "Float32", "radius_m", 1);
  for (std::size_t i = 0; i < n; ++i) append_float(out, q.radius_m[i]);
  close_array(out);
  const auto vectors = [&](const char* name, const std::vector<double>& v) {
    open_array(out, "Float32", name, 3);
    for (std::size_t i = 0; i < 3 * n; ++i) append_float(out, v[i]);
    close_array(out);
  };
  vectors("velocity_m_s", q.velocity_m_s);
  vectors("angular_velocity_rad_s", q.angular_velocity_rad_s);
  open_array(out, "Float32", "contact_force_n", 1);
  for (std::size_t i = 0; i < n; ++i) append_float(out, frame.contact_force_n[i]);
  close_array(out);
  out += "      </PointData>\n      <Points>\n";
  vectors("position_m", q.position_m);
  out += "      </Points>\n      <Cells>\n";
  open_array(out, "Int64", "connectivity", 1);
  for (std::size_t k = 0; k < n; ++k) append_integer(out, k);
  close_array(out);
  finish_cells(out, n, 1, "1");  // VTK_VERTEX
  return out;
}

std::string meshes_vtu(const shear::SnapshotFrame& frame) {
  std::size_t points = 0, triangles = 0;
  for (const auto& mesh : frame.meshes) {
    points += mesh.vertices_m.size();
    triangles += mesh.triangles.size();
  }
  std::string out = header(frame.time_s());
  out += "    <Piece NumberOfPoints=\"" + std::to_string(points) + "\" NumberOfCells=\"" + std::to_string(triangles) +
         "\">\n";
  out += "      <CellData Scalars=\"mesh\">\n";
  open_array(out, "Int32", "mesh", 1);
  for (std::size_t m = 0; m < frame.meshes.size(); ++m) {
    for (std::size_t t = 0; t < frame.meshes[m].triangles.size(); ++t) append_integer(out, m);
  }
  close_array(out);
  out += "      </CellData>\n      <Points>\n";
  open_array(out, "Float32", "position_m", 3);
  for (const auto& mesh : frame.meshes) {
    for (const auto& p : mesh.vertices_m) {
      append_float(out, p[0]);
      append_float(out, p[1]);
      append_float(out, p[2]);
    }
  }
  close_array(out);
  out += "      </Points>\n      <Cells>\n";
  open_array(out, "Int64", "connectivity", 1);
  std::size_t first = 0;
  for (const auto& mesh : frame.meshes) {
    for (const auto& t : mesh.triangles) {
      for (const std::uint32_t v : t) append_integer(out, first + v);
    }
    first += mesh.vertices_m.size();
  }
  close_array(out);
  finish_cells(out, triangles, 3, "5");  // VTK_TRIANGLE
  return out;
}

SnapshotWriter::SnapshotWriter(std::string folder, std::string case_id)
    : folder_(std::move(folder)), case_id_(std::move(case_id)) {
  const fs::path case_folder = fs::path(folder_) / case_id_;
  std::error_code ec;
  fs::create_directories(case_folder, ec);
  if (ec || !fs::is_directory(case_folder)) {
    throw std::runtime_error(case_folder.string() +
                             ": cannot create the snapshot folder: " + (ec ? ec.message() : "not a folder"));
  }
  // What an earlier run of this case left: a shorter run must not show its stale steps.
  for (const auto& entry : fs::directory_iterator(case_folder, ec)) {
    const std::string name = entry.path().filename().string();
    const bool ours = (name.starts_with("particles_") || name.starts_with("meshes_")) && name.ends_with(".vtu");
    if (ours) fs::remove(entry.path(), ec);
  }
  fs::remove(collection_path(), ec);
}

std::string SnapshotWriter::collection_path() const { return (fs::path(folder_) / (case_id_ + ".pvd")).string(); }

void SnapshotWriter::write(const shear::SnapshotFrame& frame, const std::string& phase) {
  const std::size_t k = entries_.size();
  Entry e{frame.time_s(), phase, case_id_ + "/" + indexed_name("particles", k),
          case_id_ + "/" + indexed_name("meshes", k)};
  write_text_atomically((fs::path(folder_) / e.particles_file).string(), particles_vtu(frame));
  write_text_atomically((fs::path(folder_) / e.meshes_file).string(), meshes_vtu(frame));
  entries_.push_back(std::move(e));

  // The collection: part 0 the particles, part 1 the meshes of each time step.
  std::string pvd =
      "<?xml version=\"1.0\"?>\n"
      "<!-- cofsweep snapshots of case " +
      xml_escaped(case_id_) +
      ": part 0 particles, part 1 meshes -->\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (const Entry& s : entries_) {
    for (const auto& [part, name, file] :
         {std::tuple{0, "particles", &s.particles_file}, std::tuple{1, "meshes", &s.meshes_file}}) {
      pvd += "    <DataSet timestep=\"" + full_precision(s.time_s) + "\" group=\"\" part=\"" + std::to_string(part) +
             "\" name=\"" + name + "\" phase=\"" + xml_escaped(s.phase) + "\" file=\"" + xml_escaped(*file) + "\"/>\n";
    }
  }
  pvd += "  </Collection>\n</VTKFile>\n";
  write_text_atomically(collection_path(), pvd);
}

shear::PhaseHook SnapshotWriter::phase_hook() {
  return shear::frame_phase_hook([this](const shear::SnapshotFrame& f, const std::string& phase) { write(f, phase); });
}

shear::ShearWatch SnapshotWriter::shear_watch(double every_m) {
  return shear::frame_shear_watch(every_m,
                                  [this](const shear::SnapshotFrame& f, const std::string& label) { write(f, label); });
}

}  // namespace cofsweep::store
