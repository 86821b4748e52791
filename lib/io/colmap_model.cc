#include "lib/io/colmap_model.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>

#include "lib/util/atomic_file.h"
#include "lib/util/binary_reader.h"
#include "lib/util/text.h"

namespace mvg {
namespace {

bool FileExists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

bool DirExists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

std::string Join(const std::string& dir, const char* name) {
  if (dir.empty() || dir.back() == '/') return dir + name;
  return dir + "/" + name;
}

Eigen::Quaterniond NormalizedQuaternion(double w, double x, double y, double z,
                                        const std::function<void(const std::string&)>& fail) {
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  // Text models often carry 6-digit quaternions; anything farther from unit
  // than rounding explains is corrupt.
  if (!(std::abs(norm - 1) < 1e-2)) {
    fail("quaternion (" + FormatDouble(w) + ", " + FormatDouble(x) + ", " + FormatDouble(y) +
         ", " + FormatDouble(z) + ") is not unit (norm " + FormatDouble(norm) + ")");
  }
  // Already-unit quaternions are kept bit-exact, so that reading what we
  // wrote gives back the same numbers; only rounding-off ones are normalized.
  if (std::abs(norm - 1) > 1e-12) q.coeffs() /= norm;
  return q;
}

// Location of each image's 2D points in the file, for dangling-id messages.
struct Point2DLocation {
  std::string file;
  int line = 0;  // 0 for binary.
};

// Checks points2D -> points3D links against the points' tracks; tracks were
// checked against images while reading points3D.
void CheckPoint2DLinks(const Reconstruction& reconstruction,
                       const std::map<image_t, Point2DLocation>& locations) {
  for (const auto& [image_id, image] : reconstruction.images) {
    for (size_t idx = 0; idx < image.points2D.size(); ++idx) {
      const Point2D& point2D = image.points2D[idx];
      if (!point2D.HasPoint3D()) continue;
      const auto it = reconstruction.points3D.find(point2D.point3D_id);
      const Point2DLocation& location = locations.at(image_id);
      const std::string where = location.file + (location.line ? ":" + std::to_string(location.line) : "") +
                                ": image " + std::to_string(image_id) + " point2D " +
                                std::to_string(idx);
      if (it == reconstruction.points3D.end()) {
        throw ParseError(where + " refers to missing point3D " +
                         std::to_string(point2D.point3D_id));
      }
      const auto& track = it->second.track;
      const TrackElement element{image_id, static_cast<point2D_t>(idx)};
      if (std::find(track.begin(), track.end(), element) == track.end()) {
        throw ParseError(where + " refers to point3D " + std::to_string(point2D.point3D_id) +
                         " whose track does not contain it");
      }
    }
  }
}

// Checks one track element against the images read so far.
std::string CheckTrackElement(const Reconstruction& reconstruction, point3D_t point3D_id,
                              const TrackElement& element) {
  const auto image = reconstruction.images.find(element.image_id);
  if (image == reconstruction.images.end()) {
    return "point3D " + std::to_string(point3D_id) + " track refers to missing image " +
           std::to_string(element.image_id);
  }
  if (element.point2D_idx >= image->second.points2D.size()) {
    return "point3D " + std::to_string(point3D_id) + " track refers to point2D " +
           std::to_string(element.point2D_idx) + " of image " + std::to_string(element.image_id) +
           ", which has " + std::to_string(image->second.points2D.size());
  }
  const point3D_t linked = image->second.points2D[element.point2D_idx].point3D_id;
  if (linked != point3D_id) {
    return "point3D " + std::to_string(point3D_id) + " track entry (" +
           std::to_string(element.image_id) + ", " + std::to_string(element.point2D_idx) +
           ") is linked to " +
           (linked == kInvalidPoint3DId ? std::string("no point3D") : "point3D " + std::to_string(linked)) +
           " in the images file";
  }
  return "";
}

// ---------------------------------------------------------------- text

void ReadCamerasText(const std::string& path, Reconstruction* reconstruction) {
  TextReader reader(path);
  std::vector<std::string> tokens;
  while (reader.NextTokens(&tokens)) {
    if (tokens.size() < 4) reader.Fail("expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]");
    Camera camera;
    const uint64_t id = reader.ToUint(tokens[0], "CAMERA_ID");
    if (id >= kInvalidCameraId) reader.Fail("CAMERA_ID out of range: " + tokens[0]);
    camera.camera_id = static_cast<camera_t>(id);
    const auto model_id = CameraModelIdFromName(tokens[1]);
    if (!model_id) {
      reader.Fail("unknown camera model '" + tokens[1] + "' (known: " + AllCameraModelNames() + ")");
    }
    camera.model_id = *model_id;
    camera.width = reader.ToUint(tokens[2], "WIDTH");
    camera.height = reader.ToUint(tokens[3], "HEIGHT");
    const int num_params = NumParamsOfModel(camera.model_id);
    if (static_cast<int>(tokens.size()) - 4 != num_params) {
      reader.Fail(tokens[1] + " takes " + std::to_string(num_params) + " params (" +
                  ParamsInfoOfModel(camera.model_id) + "), got " +
                  std::to_string(tokens.size() - 4));
    }
    for (int i = 0; i < num_params; ++i) {
      camera.params.push_back(reader.ToDouble(tokens[4 + i], "camera param"));
    }
    const std::string problem = camera.Validate();
    if (!problem.empty()) reader.Fail("camera " + tokens[0] + ": " + problem);
    if (!reconstruction->cameras.emplace(camera.camera_id, camera).second) {
      reader.Fail("duplicate CAMERA_ID " + tokens[0]);
    }
  }
}

void ReadImagesText(const std::string& path, Reconstruction* reconstruction,
                    std::map<image_t, Point2DLocation>* locations) {
  TextReader reader(path);
  std::string line;
  while (reader.NextRawLine(&line)) {
    std::vector<std::string> tokens = SplitWhitespace(line);
    if (tokens.empty() || tokens[0][0] == '#') continue;
    if (tokens.size() != 10) {
      reader.Fail("expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME (10 fields), got " +
                  std::to_string(tokens.size()));
    }
    Image image;
    const uint64_t id = reader.ToUint(tokens[0], "IMAGE_ID");
    if (id >= kInvalidImageId) reader.Fail("IMAGE_ID out of range: " + tokens[0]);
    image.image_id = static_cast<image_t>(id);
    double q[4];
    for (int i = 0; i < 4; ++i) q[i] = reader.ToDouble(tokens[1 + i], "quaternion");
    image.cam_from_world.rotation = NormalizedQuaternion(
        q[0], q[1], q[2], q[3], [&](const std::string& what) { reader.Fail(what); });
    for (int i = 0; i < 3; ++i) {
      image.cam_from_world.translation(i) = reader.ToDouble(tokens[5 + i], "translation");
    }
    const uint64_t camera_id = reader.ToUint(tokens[8], "CAMERA_ID");
    if (camera_id >= kInvalidCameraId || !reconstruction->cameras.count(camera_id)) {
      reader.Fail("image " + tokens[0] + " refers to missing camera " + tokens[8]);
    }
    image.camera_id = static_cast<camera_t>(camera_id);
    image.name = tokens[9];
    // The next line holds the 2D points, and is empty for an image without any.
    if (!reader.NextRawLine(&line)) {
      reader.Fail("unexpected end of file, expected the POINTS2D line of image " + tokens[0]);
    }
    tokens = SplitWhitespace(line);
    if (tokens.size() % 3 != 0) {
      reader.Fail("POINTS2D line has " + std::to_string(tokens.size()) +
                  " fields, expected triples X Y POINT3D_ID");
    }
    image.points2D.resize(tokens.size() / 3);
    for (size_t i = 0; i < image.points2D.size(); ++i) {
      Point2D& point2D = image.points2D[i];
      point2D.xy.x() = reader.ToDouble(tokens[3 * i], "point2D X");
      point2D.xy.y() = reader.ToDouble(tokens[3 * i + 1], "point2D Y");
      const int64_t point3D_id = reader.ToInt(tokens[3 * i + 2], "POINT3D_ID");
      if (point3D_id < -1) reader.Fail("POINT3D_ID must be -1 or non-negative: " + tokens[3 * i + 2]);
      point2D.point3D_id = point3D_id == -1 ? kInvalidPoint3DId : static_cast<point3D_t>(point3D_id);
    }
    (*locations)[image.image_id] = {path, reader.line_number()};
    if (!reconstruction->images.emplace(image.image_id, std::move(image)).second) {
      reader.Fail("duplicate IMAGE_ID " + std::to_string(id));
    }
  }
}

void ReadPoints3DText(const std::string& path, Reconstruction* reconstruction) {
  TextReader reader(path);
  std::vector<std::string> tokens;
  while (reader.NextTokens(&tokens)) {
    if (tokens.size() < 8 || (tokens.size() - 8) % 2 != 0) {
      reader.Fail("expected POINT3D_ID X Y Z R G B ERROR TRACK[] as (IMAGE_ID, POINT2D_IDX), got " +
                  std::to_string(tokens.size()) + " fields");
    }
    const int64_t signed_id = reader.ToInt(tokens[0], "POINT3D_ID");
    if (signed_id < 0) reader.Fail("POINT3D_ID must be non-negative: " + tokens[0]);
    const point3D_t id = static_cast<point3D_t>(signed_id);
    Point3D point3D;
    for (int i = 0; i < 3; ++i) point3D.xyz(i) = reader.ToDouble(tokens[1 + i], "point3D coordinate");
    for (int i = 0; i < 3; ++i) {
      const uint64_t c = reader.ToUint(tokens[4 + i], "colour");
      if (c > 255) reader.Fail("colour out of range 0..255: " + tokens[4 + i]);
      point3D.color[i] = static_cast<uint8_t>(c);
    }
    point3D.error = reader.ToDouble(tokens[7], "ERROR");
    for (size_t i = 8; i < tokens.size(); i += 2) {
      TrackElement element;
      const uint64_t image_id = reader.ToUint(tokens[i], "IMAGE_ID");
      const uint64_t idx = reader.ToUint(tokens[i + 1], "POINT2D_IDX");
      if (image_id >= kInvalidImageId || idx > std::numeric_limits<point2D_t>::max()) {
        reader.Fail("track entry out of range: " + tokens[i] + " " + tokens[i + 1]);
      }
      element.image_id = static_cast<image_t>(image_id);
      element.point2D_idx = static_cast<point2D_t>(idx);
      const std::string problem = CheckTrackElement(*reconstruction, id, element);
      if (!problem.empty()) reader.Fail(problem);
      point3D.track.push_back(element);
    }
    if (!reconstruction->points3D.emplace(id, std::move(point3D)).second) {
      reader.Fail("duplicate POINT3D_ID " + tokens[0]);
    }
  }
}

// ---------------------------------------------------------------- binary

void ReadCamerasBinary(const std::string& path, Reconstruction* reconstruction) {
  BinaryReader reader(path);
  const uint64_t num_cameras = reader.ReadCount("number of cameras", 24);
  for (uint64_t i = 0; i < num_cameras; ++i) {
    Camera camera;
    camera.camera_id = reader.Read<uint32_t>("CAMERA_ID");
    const int32_t model = reader.Read<int32_t>("MODEL_ID");
    const auto model_id = CameraModelIdFromInt(model);
    if (!model_id) reader.Fail("unknown camera model id " + std::to_string(model));
    camera.model_id = *model_id;
    camera.width = reader.Read<uint64_t>("WIDTH");
    camera.height = reader.Read<uint64_t>("HEIGHT");
    for (int k = 0; k < NumParamsOfModel(camera.model_id); ++k) {
      camera.params.push_back(reader.ReadFinite("camera param"));
    }
    const std::string problem = camera.Validate();
    if (!problem.empty()) reader.Fail("camera " + std::to_string(camera.camera_id) + ": " + problem);
    if (!reconstruction->cameras.emplace(camera.camera_id, camera).second) {
      reader.Fail("duplicate CAMERA_ID " + std::to_string(camera.camera_id));
    }
  }
  if (!reader.AtEnd()) reader.Fail("trailing bytes after " + std::to_string(num_cameras) + " cameras");
}

void ReadImagesBinary(const std::string& path, Reconstruction* reconstruction,
                      std::map<image_t, Point2DLocation>* locations) {
  BinaryReader reader(path);
  const uint64_t num_images = reader.ReadCount("number of images", 73);
  for (uint64_t i = 0; i < num_images; ++i) {
    Image image;
    image.image_id = reader.Read<uint32_t>("IMAGE_ID");
    double q[4];
    for (double& v : q) v = reader.ReadFinite("quaternion");
    image.cam_from_world.rotation = NormalizedQuaternion(
        q[0], q[1], q[2], q[3], [&](const std::string& what) { reader.Fail(what); });
    for (int k = 0; k < 3; ++k) image.cam_from_world.translation(k) = reader.ReadFinite("translation");
    image.camera_id = reader.Read<uint32_t>("CAMERA_ID");
    if (!reconstruction->cameras.count(image.camera_id)) {
      reader.Fail("image " + std::to_string(image.image_id) + " refers to missing camera " +
                  std::to_string(image.camera_id));
    }
    image.name = reader.ReadString("image NAME");
    const uint64_t num_points2D = reader.ReadCount("number of points2D", 24);
    image.points2D.resize(num_points2D);
    for (Point2D& point2D : image.points2D) {
      point2D.xy.x() = reader.ReadFinite("point2D X");
      point2D.xy.y() = reader.ReadFinite("point2D Y");
      point2D.point3D_id = reader.Read<uint64_t>("POINT3D_ID");
    }
    (*locations)[image.image_id] = {path, 0};
    const image_t id = image.image_id;
    if (!reconstruction->images.emplace(id, std::move(image)).second) {
      reader.Fail("duplicate IMAGE_ID " + std::to_string(id));
    }
  }
  if (!reader.AtEnd()) reader.Fail("trailing bytes after " + std::to_string(num_images) + " images");
}

void ReadPoints3DBinary(const std::string& path, Reconstruction* reconstruction) {
  BinaryReader reader(path);
  const uint64_t num_points = reader.ReadCount("number of points3D", 43);
  for (uint64_t i = 0; i < num_points; ++i) {
    const point3D_t id = reader.Read<uint64_t>("POINT3D_ID");
    Point3D point3D;
    for (int k = 0; k < 3; ++k) point3D.xyz(k) = reader.ReadFinite("point3D coordinate");
    for (int k = 0; k < 3; ++k) point3D.color[k] = reader.Read<uint8_t>("colour");
    point3D.error = reader.ReadFinite("ERROR");
    const uint64_t track_length = reader.ReadCount("track length", 8);
    point3D.track.resize(track_length);
    for (TrackElement& element : point3D.track) {
      element.image_id = reader.Read<uint32_t>("IMAGE_ID");
      element.point2D_idx = reader.Read<uint32_t>("POINT2D_IDX");
      const std::string problem = CheckTrackElement(*reconstruction, id, element);
      if (!problem.empty()) reader.Fail(problem);
    }
    if (!reconstruction->points3D.emplace(id, std::move(point3D)).second) {
      reader.Fail("duplicate POINT3D_ID " + std::to_string(id));
    }
  }
  if (!reader.AtEnd()) reader.Fail("trailing bytes after " + std::to_string(num_points) + " points3D");
}

template <typename T>
void WriteBinary(std::ostream& stream, const T& value) {
  stream.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

bool ReadModelImpl(const std::string& dir, Reconstruction* reconstruction, std::string* error,
                   bool binary) {
  Reconstruction result;
  try {
    std::map<image_t, Point2DLocation> locations;
    if (binary) {
      ReadCamerasBinary(Join(dir, "cameras.bin"), &result);
      ReadImagesBinary(Join(dir, "images.bin"), &result, &locations);
      ReadPoints3DBinary(Join(dir, "points3D.bin"), &result);
    } else {
      ReadCamerasText(Join(dir, "cameras.txt"), &result);
      ReadImagesText(Join(dir, "images.txt"), &result, &locations);
      ReadPoints3DText(Join(dir, "points3D.txt"), &result);
    }
    CheckPoint2DLinks(result, locations);
  } catch (const ParseError& e) {
    *error = e.what();
    return false;
  }
  *reconstruction = std::move(result);
  return true;
}

}  // namespace

std::string DetectColmapModelFormat(const std::string& dir) {
  auto all = [&](const char* ext) {
    for (const char* name : {"cameras", "images", "points3D"}) {
      if (!FileExists(Join(dir, (std::string(name) + ext).c_str()))) return false;
    }
    return true;
  };
  if (all(".bin")) return "bin";
  if (all(".txt")) return "txt";
  return "";
}

bool ReadColmapModel(const std::string& dir, Reconstruction* reconstruction, std::string* error) {
  if (!DirExists(dir)) {
    *error = "model folder does not exist: " + dir;
    return false;
  }
  const std::string format = DetectColmapModelFormat(dir);
  if (format.empty()) {
    *error = dir + ": no COLMAP model (expected cameras, images and points3D as .bin or .txt)";
    return false;
  }
  return ReadModelImpl(dir, reconstruction, error, format == "bin");
}

bool ReadColmapModelText(const std::string& dir, Reconstruction* reconstruction,
                         std::string* error) {
  return ReadModelImpl(dir, reconstruction, error, false);
}

bool ReadColmapModelBinary(const std::string& dir, Reconstruction* reconstruction,
                           std::string* error) {
  return ReadModelImpl(dir, reconstruction, error, true);
}

bool ReadColmapCameras(const std::string& path, std::map<camera_t, Camera>* cameras,
                       std::string* error) {
  Reconstruction result;
  try {
    const bool binary = path.size() >= 4 && path.compare(path.size() - 4, 4, ".bin") == 0;
    if (binary) {
      ReadCamerasBinary(path, &result);
    } else {
      ReadCamerasText(path, &result);
    }
  } catch (const ParseError& e) {
    *error = e.what();
    return false;
  }
  if (result.cameras.empty()) {
    *error = path + ": no cameras";
    return false;
  }
  *cameras = std::move(result.cameras);
  return true;
}

namespace {
void WriteCamerasTextTo(std::ostream& stream, const std::map<camera_t, Camera>& cameras,
                        const std::string& comment) {
  stream.precision(17);
  if (!comment.empty()) stream << "# " << comment << "\n";
  stream << "# Camera list with one line of data per camera:\n"
         << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
         << "# Number of cameras: " << cameras.size() << "\n";
  for (const auto& [id, camera] : cameras) {
    stream << id << " " << camera.ModelName() << " " << camera.width << " " << camera.height;
    for (double p : camera.params) stream << " " << p;
    stream << "\n";
  }
}
}  // namespace

bool WriteColmapCamerasText(const std::map<camera_t, Camera>& cameras, const std::string& path,
                            std::string* error, const std::string& comment) {
  AtomicFile file(path);
  if (!file.ok()) {
    *error = "cannot write " + path + ": " + std::strerror(errno);
    return false;
  }
  WriteCamerasTextTo(file.stream(), cameras, comment);
  return file.Commit(error);
}

bool WriteColmapModel(const Reconstruction& model, const std::string& dir,
                      ModelFormat format, std::string* error, const std::string& comment) {
  // Unregistered images are not part of a model file.
  Reconstruction storage;
  const Reconstruction& reconstruction = model.RegisteredOnly(&storage);
  if (!DirExists(dir)) {
    *error = "output folder does not exist: " + dir;
    return false;
  }
  const bool binary = format == ModelFormat::kBinary;
  const char* ext = binary ? ".bin" : ".txt";
  AtomicFile cameras_file(Join(dir, (std::string("cameras") + ext).c_str()));
  AtomicFile images_file(Join(dir, (std::string("images") + ext).c_str()));
  AtomicFile points_file(Join(dir, (std::string("points3D") + ext).c_str()));
  for (AtomicFile* file : {&cameras_file, &images_file, &points_file}) {
    if (!file->ok()) {
      *error = "cannot write " + file->path() + ": " + std::strerror(errno);
      return false;
    }
  }
  if (binary) {
    std::ostream& cameras = cameras_file.stream();
    WriteBinary<uint64_t>(cameras, reconstruction.cameras.size());
    for (const auto& [id, camera] : reconstruction.cameras) {
      WriteBinary<uint32_t>(cameras, id);
      WriteBinary<int32_t>(cameras, static_cast<int32_t>(camera.model_id));
      WriteBinary<uint64_t>(cameras, camera.width);
      WriteBinary<uint64_t>(cameras, camera.height);
      for (double p : camera.params) WriteBinary<double>(cameras, p);
    }
    std::ostream& images = images_file.stream();
    WriteBinary<uint64_t>(images, reconstruction.images.size());
    for (const auto& [id, image] : reconstruction.images) {
      WriteBinary<uint32_t>(images, id);
      const Eigen::Quaterniond& q = image.cam_from_world.rotation;
      for (double v : {q.w(), q.x(), q.y(), q.z()}) WriteBinary<double>(images, v);
      for (int k = 0; k < 3; ++k) WriteBinary<double>(images, image.cam_from_world.translation(k));
      WriteBinary<uint32_t>(images, image.camera_id);
      images.write(image.name.c_str(), image.name.size() + 1);
      WriteBinary<uint64_t>(images, image.points2D.size());
      for (const Point2D& point2D : image.points2D) {
        WriteBinary<double>(images, point2D.xy.x());
        WriteBinary<double>(images, point2D.xy.y());
        WriteBinary<uint64_t>(images, point2D.point3D_id);
      }
    }
    std::ostream& points = points_file.stream();
    WriteBinary<uint64_t>(points, reconstruction.points3D.size());
    for (const auto& [id, point3D] : reconstruction.points3D) {
      WriteBinary<uint64_t>(points, id);
      for (int k = 0; k < 3; ++k) WriteBinary<double>(points, point3D.xyz(k));
      for (int k = 0; k < 3; ++k) WriteBinary<uint8_t>(points, point3D.color[k]);
      WriteBinary<double>(points, point3D.error);
      WriteBinary<uint64_t>(points, point3D.track.size());
      for (const TrackElement& element : point3D.track) {
        WriteBinary<uint32_t>(points, element.image_id);
        WriteBinary<uint32_t>(points, element.point2D_idx);
      }
    }
  } else {
    const std::string header = comment.empty() ? "" : "# " + comment + "\n";
    WriteCamerasTextTo(cameras_file.stream(), reconstruction.cameras, comment);
    const size_t num_observations = reconstruction.NumObservations();
    const double mean_observations_per_image =
        reconstruction.images.empty() ? 0.0 : double(num_observations) / reconstruction.images.size();
    const double mean_track_length =
        reconstruction.points3D.empty() ? 0.0 : double(num_observations) / reconstruction.points3D.size();
    std::ostream& images = images_file.stream();
    images.precision(17);
    images << header << "# Image list with two lines of data per image:\n"
           << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
           << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
           << "# Number of images: " << reconstruction.images.size()
           << ", mean observations per image: " << mean_observations_per_image << "\n";
    for (const auto& [id, image] : reconstruction.images) {
      const Eigen::Quaterniond& q = image.cam_from_world.rotation;
      const Eigen::Vector3d& t = image.cam_from_world.translation;
      images << id << " " << q.w() << " " << q.x() << " " << q.y() << " " << q.z() << " " << t.x()
             << " " << t.y() << " " << t.z() << " " << image.camera_id << " " << image.name << "\n";
      bool first = true;
      for (const Point2D& point2D : image.points2D) {
        if (!first) images << " ";
        first = false;
        images << point2D.xy.x() << " " << point2D.xy.y() << " ";
        if (point2D.HasPoint3D()) {
          images << point2D.point3D_id;
        } else {
          images << -1;
        }
      }
      images << "\n";
    }
    std::ostream& points = points_file.stream();
    points.precision(17);
    points << header << "# 3D point list with one line of data per point:\n"
           << "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
           << "# Number of points: " << reconstruction.points3D.size()
           << ", mean track length: " << mean_track_length << "\n";
    for (const auto& [id, point3D] : reconstruction.points3D) {
      points << id << " " << point3D.xyz.x() << " " << point3D.xyz.y() << " " << point3D.xyz.z()
             << " " << int(point3D.color[0]) << " " << int(point3D.color[1]) << " "
             << int(point3D.color[2]) << " " << point3D.error;
      for (const TrackElement& element : point3D.track) {
        points << " " << element.image_id << " " << element.point2D_idx;
      }
      points << "\n";
    }
  }
  for (AtomicFile* file : {&cameras_file, &images_file, &points_file}) {
    if (!file->ok()) {
      *error = "write failed: " + file->path();
      return false;
    }
  }
  for (AtomicFile* file : {&cameras_file, &images_file, &points_file}) {
    if (!file->Commit(error)) return false;
  }
  return true;
}

}  // namespace mvg
