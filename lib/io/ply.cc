#include "lib/io/ply.h"

#include <sstream>

#include "lib/util/atomic_file.h"
#include "lib/util/text.h"

namespace mvg {

bool WritePly(const Reconstruction& model, const std::string& path, std::string* error,
              const PlyOptions& options) {
  // Unregistered images are not part of a model file.
  Reconstruction storage;
  const Reconstruction& reconstruction = model.RegisteredOnly(&storage);
  const size_t num_vertices =
      reconstruction.points3D.size() + (options.with_cameras ? reconstruction.images.size() : 0);
  std::ostringstream out;
  out << "ply\nformat ascii 1.0\n";
  if (!options.comment.empty()) out << "comment " << options.comment << "\n";
  out << "element vertex " << num_vertices << "\n"
      << "property double x\nproperty double y\nproperty double z\n"
      << "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (const auto& [id, point3D] : reconstruction.points3D) {
    out << FormatDouble(point3D.xyz.x()) << " " << FormatDouble(point3D.xyz.y()) << " "
        << FormatDouble(point3D.xyz.z()) << " " << int(point3D.color[0]) << " "
        << int(point3D.color[1]) << " " << int(point3D.color[2]) << "\n";
  }
  if (options.with_cameras) {
    for (const auto& [id, image] : reconstruction.images) {
      const Eigen::Vector3d center_in_world = image.CenterInWorld();
      out << FormatDouble(center_in_world.x()) << " " << FormatDouble(center_in_world.y()) << " "
          << FormatDouble(center_in_world.z()) << " 255 0 0\n";
    }
  }
  return WriteFileAtomic(path, out.str(), error);
}

bool ReadPlyPoints(const std::string& path, std::vector<Eigen::Vector3d>* points,
                   std::vector<std::array<uint8_t, 3>>* colors, std::string* error) {
  try {
    TextReader reader(path);
    std::string line;
    if (!reader.NextRawLine(&line) || line != "ply") reader.Fail("not a PLY file (no 'ply' magic)");
    uint64_t num_vertices = 0;
    std::vector<std::string> properties;
    bool in_vertex = false, ascii = false;
    while (true) {
      if (!reader.NextRawLine(&line)) reader.Fail("unexpected end of file in header");
      const auto tokens = SplitWhitespace(line);
      if (tokens.empty()) continue;
      if (tokens[0] == "end_header") break;
      if (tokens[0] == "format") ascii = tokens.size() > 1 && tokens[1] == "ascii";
      if (tokens[0] == "element") {
        in_vertex = tokens.size() == 3 && tokens[1] == "vertex";
        if (in_vertex) num_vertices = reader.ToUint(tokens[2], "vertex count");
      }
      if (tokens[0] == "property" && in_vertex && tokens.size() == 3) properties.push_back(tokens[2]);
    }
    if (!ascii) reader.Fail("only ASCII PLY is supported");
    auto index_of = [&](const char* name) {
      for (size_t i = 0; i < properties.size(); ++i) if (properties[i] == name) return int(i);
      return -1;
    };
    const int ix = index_of("x"), iy = index_of("y"), iz = index_of("z");
    const int ir = index_of("red"), ig = index_of("green"), ib = index_of("blue");
    if (ix < 0 || iy < 0 || iz < 0) reader.Fail("vertex element lacks x, y or z");
    points->clear();
    colors->clear();
    std::vector<std::string> tokens;
    for (uint64_t i = 0; i < num_vertices; ++i) {
      reader.ExpectTokens(&tokens, "vertex " + std::to_string(i));
      if (tokens.size() != properties.size()) {
        reader.Fail("vertex has " + std::to_string(tokens.size()) + " fields, expected " +
                    std::to_string(properties.size()));
      }
      points->emplace_back(reader.ToDouble(tokens[ix], "x"), reader.ToDouble(tokens[iy], "y"),
                           reader.ToDouble(tokens[iz], "z"));
      std::array<uint8_t, 3> color = {0, 0, 0};
      if (ir >= 0 && ig >= 0 && ib >= 0) {
        for (int k = 0; k < 3; ++k) {
          const uint64_t c = reader.ToUint(tokens[k == 0 ? ir : k == 1 ? ig : ib], "colour");
          if (c > 255) reader.Fail("colour out of range: " + std::to_string(c));
          color[k] = static_cast<uint8_t>(c);
        }
      }
      colors->push_back(color);
    }
    return true;
  } catch (const ParseError& e) {
    *error = e.what();
    return false;
  }
}

}  // namespace mvg
