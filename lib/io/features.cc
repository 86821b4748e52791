#include "lib/io/features.h"

#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "lib/util/atomic_file.h"
#include "lib/util/binary_reader.h"
#include "lib/util/text.h"

namespace mvg {
namespace {

constexpr char kMatchesMagic[8] = {'M', 'V', 'G', 'F', 'E', 'A', 'T', '1'};
constexpr char kGeometriesMagic[8] = {'M', 'V', 'G', 'T', 'V', 'G', 'S', '1'};
constexpr char kCorrespondencesMagic[8] = {'M', 'V', 'G', 'C', 'O', 'R', 'R', '1'};

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
bool WantBinary(const std::string& path) { return EndsWith(path, ".bin"); }

bool HasMagic(const std::string& path, const char* magic) {
  std::ifstream in(path, std::ios::binary);
  char buffer[8] = {0};
  in.read(buffer, 8);
  return in.gcount() == 8 && std::memcmp(buffer, magic, 8) == 0;
}


template <typename T>
void Put(std::ostream& out, T value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

void WriteHeader(std::ostream& out, const std::string& comment) {
  if (!comment.empty()) out << "# " << comment << "\n";
}

std::string D(double v) { return FormatDouble(v); }

// docs/conventions.md: a quaternion off unit by more than rounding is
// normalized; one within 1e-12 is kept as written, so that reading and
// writing again gives the same bytes (merged shards equal a single run).
Eigen::Quaterniond UnitIfOff(const Eigen::Quaterniond& q) {
  return std::abs(q.norm() - 1) > 1e-12 ? q.normalized() : q;
}

void WriteMatrix(std::ostream& out, const char* tag, const Eigen::Matrix3d& M) {
  out << tag;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out << ' ' << D(M(r, c));
  }
  out << '\n';
}

void ExpectSize(const TextReader& reader, const std::vector<std::string>& tokens, size_t n,
                const std::string& what) {
  if (tokens.size() != n) {
    reader.Fail(what + ": expected " + std::to_string(n) + " fields, got " +
                std::to_string(tokens.size()));
  }
}

image_t ToImageId(const TextReader& reader, const std::string& token) {
  const uint64_t id = reader.ToUint(token, "image id");
  if (id >= kInvalidImageId) reader.Fail("image id out of range: '" + token + "'");
  return static_cast<image_t>(id);
}
camera_t ToCameraId(const TextReader& reader, const std::string& token) {
  const uint64_t id = reader.ToUint(token, "camera id");
  if (id >= kInvalidCameraId) reader.Fail("camera id out of range: '" + token + "'");
  return static_cast<camera_t>(id);
}
uint32_t ToIndex(const TextReader& reader, const std::string& token, const char* what) {
  const uint64_t v = reader.ToUint(token, what);
  if (v > 0xffffffffu) reader.Fail(std::string(what) + " out of range: '" + token + "'");
  return static_cast<uint32_t>(v);
}

bool Finish(AtomicFile* file, std::string* error) { return file->Commit(error); }

// A file of 0 bytes is never valid (every writer writes a header): it is a
// failed or interrupted write, not "no records". A missing file is left to
// the readers' own message.
void RefuseEmptyFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (in && in.tellg() == 0) throw ParseError(path + ": empty file (0 bytes)");
}

}  // namespace

// ---------------------------------------------------------------- matches

bool ReadFeatureMatches(const std::string& path, FeatureMatches* features, std::string* error) {
  FeatureMatches result;
  try {
    RefuseEmptyFile(path);
    if (HasMagic(path, kMatchesMagic)) {
      BinaryReader in(path);
      in.ExpectMagic(kMatchesMagic);
      const uint64_t num_images = in.ReadCount("number of images", 25);
      for (uint64_t i = 0; i < num_images; ++i) {
        ImageKeypoints image;
        image.image_id = in.Read<uint32_t>("image id");
        image.camera_id = in.Read<uint32_t>("camera id");
        image.name = in.ReadBytes(in.ReadCount("name length", 1), "name");
        const uint64_t num_keypoints = in.ReadCount("number of keypoints", 0);
        image.has_shape = in.Read<uint8_t>("has_shape") != 0;
        image.descriptor_dim = in.Read<uint32_t>("descriptor dimension");
        // Each keypoint holds x, y (and scale, orientation) and its descriptor.
        in.CheckCount(num_keypoints, (image.has_shape ? 32 : 16) + size_t(image.descriptor_dim), "number of keypoints");
        image.keypoints.resize(num_keypoints);
        for (Keypoint& kp : image.keypoints) {
          kp.xy.x() = in.ReadFinite("keypoint x");
          kp.xy.y() = in.ReadFinite("keypoint y");
          if (image.has_shape) {
            kp.scale = in.ReadFinite("keypoint scale");
            kp.orientation = in.ReadFinite("keypoint orientation");
          }
        }
        const std::string desc = in.ReadBytes(num_keypoints * image.descriptor_dim, "descriptors");
        image.descriptors.assign(desc.begin(), desc.end());
        if (!result.images.emplace(image.image_id, std::move(image)).second) in.Fail("duplicate image id");
      }
      const uint64_t num_pairs = in.ReadCount("number of pairs", 16);
      for (uint64_t p = 0; p < num_pairs; ++p) {
        ImagePairMatches pair;
        pair.image_id1 = in.Read<uint32_t>("image id 1");
        pair.image_id2 = in.Read<uint32_t>("image id 2");
        pair.matches.resize(in.ReadCount("number of matches", 8));
        for (FeatureMatch& m : pair.matches) {
          m.point2D_idx1 = in.Read<uint32_t>("match index 1");
          m.point2D_idx2 = in.Read<uint32_t>("match index 2");
        }
        result.pairs.push_back(std::move(pair));
      }
      in.ExpectEnd();
      const std::string problem = result.Validate();
      if (!problem.empty()) throw ParseError(path + ": " + problem);
    } else {
      TextReader in(path);
      std::vector<std::string> tokens;
      while (in.NextTokens(&tokens)) {
        if (tokens[0] == "IMAGE") {
          ExpectSize(in, tokens, 7, "IMAGE line (IMAGE IMAGE_ID CAMERA_ID NAME NUM_KEYPOINTS HAS_SHAPE DESCRIPTOR_DIM)");
          ImageKeypoints image;
          image.image_id = ToImageId(in, tokens[1]);
          image.camera_id = ToCameraId(in, tokens[2]);
          image.name = tokens[3];
          const uint64_t num_keypoints = in.ToUint(tokens[4], "number of keypoints");
          const uint64_t has_shape = in.ToUint(tokens[5], "has_shape");
          if (has_shape > 1) in.Fail("has_shape must be 0 or 1: '" + tokens[5] + "'");
          image.has_shape = has_shape == 1;
          image.descriptor_dim = ToIndex(in, tokens[6], "descriptor dimension");
          const size_t columns = 2 + (image.has_shape ? 2 : 0) + image.descriptor_dim;
          for (uint64_t k = 0; k < num_keypoints; ++k) {
            in.ExpectTokens(&tokens, "keypoint " + std::to_string(k) + " of image " + image.name);
            ExpectSize(in, tokens, columns, "keypoint line");
            Keypoint kp;
            kp.xy = Eigen::Vector2d(in.ToDouble(tokens[0], "keypoint x"), in.ToDouble(tokens[1], "keypoint y"));
            size_t c = 2;
            if (image.has_shape) {
              kp.scale = in.ToDouble(tokens[c++], "keypoint scale");
              kp.orientation = in.ToDouble(tokens[c++], "keypoint orientation");
            }
            for (; c < columns; ++c) {
              const uint64_t d = in.ToUint(tokens[c], "descriptor value");
              if (d > 255) in.Fail("descriptor value out of range 0..255: '" + tokens[c] + "'");
              image.descriptors.push_back(static_cast<uint8_t>(d));
            }
            image.keypoints.push_back(kp);
          }
          const image_t id = image.image_id;
          if (!result.images.emplace(id, std::move(image)).second) {
            in.Fail("duplicate image id " + std::to_string(id));
          }
        } else if (tokens[0] == "PAIR") {
          ExpectSize(in, tokens, 4, "PAIR line (PAIR IMAGE_ID1 IMAGE_ID2 NUM_MATCHES)");
          ImagePairMatches pair;
          pair.image_id1 = ToImageId(in, tokens[1]);
          pair.image_id2 = ToImageId(in, tokens[2]);
          const uint64_t num_matches = in.ToUint(tokens[3], "number of matches");
          for (uint64_t k = 0; k < num_matches; ++k) {
            in.ExpectTokens(&tokens, "match " + std::to_string(k));
            ExpectSize(in, tokens, 2, "match line (IDX1 IDX2)");
            pair.matches.push_back({ToIndex(in, tokens[0], "match index 1"), ToIndex(in, tokens[1], "match index 2")});
          }
          result.pairs.push_back(std::move(pair));
        } else {
          in.Fail("expected IMAGE or PAIR, got '" + tokens[0] + "'");
        }
      }
      const std::string problem = result.Validate();
      if (!problem.empty()) throw ParseError(path + ": " + problem);
    }
  } catch (const ParseError& e) {
    *error = e.what();
    return false;
  }
  *features = std::move(result);
  return true;
}

bool WriteFeatureMatches(const FeatureMatches& features, const std::string& path,
                         std::string* error, const std::string& comment) {
  const std::string problem = features.Validate();
  if (!problem.empty()) {
    *error = path + ": not written: " + problem;
    return false;
  }
  AtomicFile file(path);
  std::ostream& out = file.stream();
  if (WantBinary(path)) {
    out.write(kMatchesMagic, 8);
    Put<uint64_t>(out, features.images.size());
    for (const auto& [id, image] : features.images) {
      Put<uint32_t>(out, image.image_id);
      Put<uint32_t>(out, image.camera_id);
      Put<uint64_t>(out, image.name.size());
      out.write(image.name.data(), image.name.size());
      Put<uint64_t>(out, image.keypoints.size());
      Put<uint8_t>(out, image.has_shape ? 1 : 0);
      Put<uint32_t>(out, image.descriptor_dim);
      for (const Keypoint& kp : image.keypoints) {
        Put<double>(out, kp.xy.x());
        Put<double>(out, kp.xy.y());
        if (image.has_shape) {
          Put<double>(out, kp.scale);
          Put<double>(out, kp.orientation);
        }
      }
      out.write(reinterpret_cast<const char*>(image.descriptors.data()), image.descriptors.size());
    }
    Put<uint64_t>(out, features.pairs.size());
    for (const ImagePairMatches& pair : features.pairs) {
      Put<uint32_t>(out, pair.image_id1);
      Put<uint32_t>(out, pair.image_id2);
      Put<uint64_t>(out, pair.matches.size());
      for (const FeatureMatch& m : pair.matches) {
        Put<uint32_t>(out, m.point2D_idx1);
        Put<uint32_t>(out, m.point2D_idx2);
      }
    }
  } else {
    WriteHeader(out, comment);
    out << "# IMAGE IMAGE_ID CAMERA_ID NAME NUM_KEYPOINTS HAS_SHAPE DESCRIPTOR_DIM, then per keypoint: X Y "
           "[SCALE ORIENTATION] [DESCRIPTOR...]\n# PAIR IMAGE_ID1 IMAGE_ID2 NUM_MATCHES, then per match: IDX1 IDX2\n";
    for (const auto& [id, image] : features.images) {
      out << "IMAGE " << image.image_id << ' ' << image.camera_id << ' ' << image.name << ' '
          << image.keypoints.size() << ' ' << (image.has_shape ? 1 : 0) << ' ' << image.descriptor_dim << '\n';
      for (size_t k = 0; k < image.keypoints.size(); ++k) {
        const Keypoint& kp = image.keypoints[k];
        out << D(kp.xy.x()) << ' ' << D(kp.xy.y());
        if (image.has_shape) out << ' ' << D(kp.scale) << ' ' << D(kp.orientation);
        for (uint32_t d = 0; d < image.descriptor_dim; ++d) {
          out << ' ' << static_cast<int>(image.descriptors[k * image.descriptor_dim + d]);
        }
        out << '\n';
      }
    }
    for (const ImagePairMatches& pair : features.pairs) {
      out << "PAIR " << pair.image_id1 << ' ' << pair.image_id2 << ' ' << pair.matches.size() << '\n';
      for (const FeatureMatch& m : pair.matches) out << m.point2D_idx1 << ' ' << m.point2D_idx2 << '\n';
    }
  }
  return Finish(&file, error);
}

// ------------------------------------------------------------- geometries

bool ReadTwoViewGeometries(const std::string& path, std::vector<TwoViewGeometry>* geometries,
                           std::string* error) {
  std::vector<TwoViewGeometry> result;
  try {
    RefuseEmptyFile(path);
    if (HasMagic(path, kGeometriesMagic)) {
      BinaryReader in(path);
      in.ExpectMagic(kGeometriesMagic);
      const uint64_t n = in.ReadCount("number of geometries", 8 + 4 + 16 + 34 * 8);
      for (uint64_t g = 0; g < n; ++g) {
        TwoViewGeometry geometry;
        geometry.image_id1 = in.Read<uint32_t>("image id 1");
        geometry.image_id2 = in.Read<uint32_t>("image id 2");
        const int32_t config = in.Read<int32_t>("config");
        if (config < 0 || config > 8) in.Fail("config out of range: " + std::to_string(config));
        geometry.config = static_cast<TwoViewConfig>(config);
        const uint64_t num_inliers = in.Read<uint64_t>("number of inliers");
        geometry.num_in_front = static_cast<uint32_t>(in.Read<uint64_t>("number in front"));
        for (Eigen::Matrix3d* M : {&geometry.E, &geometry.F, &geometry.H}) {
          for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) (*M)(r, c) = in.ReadFinite("matrix entry");
          }
        }
        double q[4], t[3];
        for (double& v : q) v = in.ReadFinite("quaternion");
        for (double& v : t) v = in.ReadFinite("translation");
        geometry.cam2_from_cam1 = Rigid3d(UnitIfOff(Eigen::Quaterniond(q[0], q[1], q[2], q[3])),
                                          Eigen::Vector3d(t[0], t[1], t[2]));
        in.CheckCount(num_inliers, 8, "number of inliers");
        geometry.inlier_matches.resize(num_inliers);
        for (FeatureMatch& m : geometry.inlier_matches) {
          m.point2D_idx1 = in.Read<uint32_t>("inlier index 1");
          m.point2D_idx2 = in.Read<uint32_t>("inlier index 2");
        }
        result.push_back(std::move(geometry));
      }
      in.ExpectEnd();
    } else {
      TextReader in(path);
      std::vector<std::string> tokens;
      while (in.NextTokens(&tokens)) {
        if (tokens[0] != "GEOMETRY") in.Fail("expected GEOMETRY, got '" + tokens[0] + "'");
        ExpectSize(in, tokens, 6, "GEOMETRY line (GEOMETRY IMAGE_ID1 IMAGE_ID2 CONFIG NUM_INLIERS NUM_IN_FRONT)");
        TwoViewGeometry geometry;
        geometry.image_id1 = ToImageId(in, tokens[1]);
        geometry.image_id2 = ToImageId(in, tokens[2]);
        const auto config = TwoViewConfigFromName(tokens[3]);
        if (!config) in.Fail("unknown config: '" + tokens[3] + "'");
        geometry.config = *config;
        const uint64_t num_inliers = in.ToUint(tokens[4], "number of inliers");
        geometry.num_in_front = ToIndex(in, tokens[5], "number in front");
        const char* tags[3] = {"E", "F", "H"};
        Eigen::Matrix3d* matrices[3] = {&geometry.E, &geometry.F, &geometry.H};
        for (int m = 0; m < 3; ++m) {
          in.ExpectTokens(&tokens, std::string(tags[m]) + " line");
          if (tokens[0] != tags[m]) in.Fail(std::string("expected ") + tags[m] + ", got '" + tokens[0] + "'");
          ExpectSize(in, tokens, 10, std::string(tags[m]) + " line");
          for (int k = 0; k < 9; ++k) (*matrices[m])(k / 3, k % 3) = in.ToDouble(tokens[1 + k], "matrix entry");
        }
        in.ExpectTokens(&tokens, "CAM2_FROM_CAM1 line");
        if (tokens[0] != "CAM2_FROM_CAM1") in.Fail("expected CAM2_FROM_CAM1, got '" + tokens[0] + "'");
        ExpectSize(in, tokens, 8, "CAM2_FROM_CAM1 line (QW QX QY QZ TX TY TZ)");
        double v[7];
        for (int k = 0; k < 7; ++k) v[k] = in.ToDouble(tokens[1 + k], "pose value");
        const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
        if (std::abs(q.norm() - 1) > 1e-2) in.Fail("quaternion is not unit: norm " + D(q.norm()));
        geometry.cam2_from_cam1 = Rigid3d(UnitIfOff(q), Eigen::Vector3d(v[4], v[5], v[6]));
        for (uint64_t k = 0; k < num_inliers; ++k) {
          in.ExpectTokens(&tokens, "inlier match " + std::to_string(k));
          ExpectSize(in, tokens, 2, "inlier line (IDX1 IDX2)");
          geometry.inlier_matches.push_back({ToIndex(in, tokens[0], "inlier index 1"), ToIndex(in, tokens[1], "inlier index 2")});
        }
        result.push_back(std::move(geometry));
      }
    }
  } catch (const ParseError& e) {
    *error = e.what();
    return false;
  }
  *geometries = std::move(result);
  return true;
}

bool WriteTwoViewGeometries(const std::vector<TwoViewGeometry>& geometries,
                            const std::string& path, std::string* error, const std::string& comment) {
  AtomicFile file(path);
  std::ostream& out = file.stream();
  if (WantBinary(path)) {
    out.write(kGeometriesMagic, 8);
    Put<uint64_t>(out, geometries.size());
    for (const TwoViewGeometry& g : geometries) {
      Put<uint32_t>(out, g.image_id1);
      Put<uint32_t>(out, g.image_id2);
      Put<int32_t>(out, static_cast<int32_t>(g.config));
      Put<uint64_t>(out, g.inlier_matches.size());
      Put<uint64_t>(out, g.num_in_front);
      for (const Eigen::Matrix3d* M : {&g.E, &g.F, &g.H}) {
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) Put<double>(out, (*M)(r, c));
        }
      }
      const Eigen::Quaterniond& q = g.cam2_from_cam1.rotation;
      for (double v : {q.w(), q.x(), q.y(), q.z()}) Put<double>(out, v);
      for (int k = 0; k < 3; ++k) Put<double>(out, g.cam2_from_cam1.translation[k]);
      for (const FeatureMatch& m : g.inlier_matches) {
        Put<uint32_t>(out, m.point2D_idx1);
        Put<uint32_t>(out, m.point2D_idx2);
      }
    }
  } else {
    WriteHeader(out, comment);
    out << "# GEOMETRY IMAGE_ID1 IMAGE_ID2 CONFIG NUM_INLIERS NUM_IN_FRONT\n"
           "# E|F|H followed by 9 entries row-major; CAM2_FROM_CAM1 QW QX QY QZ TX TY TZ; then per inlier: IDX1 IDX2\n";
    for (const TwoViewGeometry& g : geometries) {
      out << "GEOMETRY " << g.image_id1 << ' ' << g.image_id2 << ' ' << TwoViewConfigName(g.config) << ' '
          << g.inlier_matches.size() << ' ' << g.num_in_front << '\n';
      WriteMatrix(out, "E", g.E);
      WriteMatrix(out, "F", g.F);
      WriteMatrix(out, "H", g.H);
      const Eigen::Quaterniond& q = g.cam2_from_cam1.rotation;
      const Eigen::Vector3d& t = g.cam2_from_cam1.translation;
      out << "CAM2_FROM_CAM1 " << D(q.w()) << ' ' << D(q.x()) << ' ' << D(q.y()) << ' ' << D(q.z()) << ' '
          << D(t.x()) << ' ' << D(t.y()) << ' ' << D(t.z()) << '\n';
      for (const FeatureMatch& m : g.inlier_matches) out << m.point2D_idx1 << ' ' << m.point2D_idx2 << '\n';
    }
  }
  return Finish(&file, error);
}

// -------------------------------------------------------- correspondences

bool ReadCorrespondences(const std::string& path, std::vector<ImageCorrespondences>* images,
                         std::string* error) {
  std::vector<ImageCorrespondences> result;
  try {
    RefuseEmptyFile(path);
    if (HasMagic(path, kCorrespondencesMagic)) {
      BinaryReader in(path);
      in.ExpectMagic(kCorrespondencesMagic);
      const uint64_t n = in.ReadCount("number of images", 24);
      std::set<image_t> seen_ids;
      for (uint64_t i = 0; i < n; ++i) {
        ImageCorrespondences image;
        image.image_id = in.Read<uint32_t>("image id");
        if (!seen_ids.insert(image.image_id).second) {
          in.Fail("image id " + std::to_string(image.image_id) + " appears twice");
        }
        image.camera_id = in.Read<uint32_t>("camera id");
        image.name = in.ReadBytes(in.ReadCount("name length", 1), "name");
        image.correspondences.resize(in.ReadCount("number of correspondences", 48));
        for (Correspondence2D3D& c : image.correspondences) {
          c.xy.x() = in.ReadFinite("x");
          c.xy.y() = in.ReadFinite("y");
          for (int k = 0; k < 3; ++k) c.xyz[k] = in.ReadFinite("point");
          c.point3D_id = in.Read<int64_t>("point3D id");
        }
        result.push_back(std::move(image));
      }
      in.ExpectEnd();
    } else {
      TextReader in(path);
      std::vector<std::string> tokens;
      std::set<image_t> seen_ids;
      while (in.NextTokens(&tokens)) {
        if (tokens[0] != "IMAGE") in.Fail("expected IMAGE, got '" + tokens[0] + "'");
        ExpectSize(in, tokens, 5, "IMAGE line (IMAGE IMAGE_ID CAMERA_ID NAME NUM_CORRESPONDENCES)");
        ImageCorrespondences image;
        image.image_id = ToImageId(in, tokens[1]);
        if (!seen_ids.insert(image.image_id).second) in.Fail("image id " + tokens[1] + " has a second IMAGE line");
        image.camera_id = ToCameraId(in, tokens[2]);
        image.name = tokens[3];
        const uint64_t n = in.ToUint(tokens[4], "number of correspondences");
        in.CheckCount(n, 12, "number of correspondences");
        for (uint64_t k = 0; k < n; ++k) {
          in.ExpectTokens(&tokens, "correspondence " + std::to_string(k) + " of image " + image.name);
          ExpectSize(in, tokens, 6, "correspondence line (X Y PX PY PZ POINT3D_ID)");
          Correspondence2D3D c;
          c.xy = Eigen::Vector2d(in.ToDouble(tokens[0], "x"), in.ToDouble(tokens[1], "y"));
          c.xyz = Eigen::Vector3d(in.ToDouble(tokens[2], "point X"), in.ToDouble(tokens[3], "point Y"),
                                  in.ToDouble(tokens[4], "point Z"));
          c.point3D_id = in.ToInt(tokens[5], "point3D id");
          if (c.point3D_id < -1) in.Fail("point3D id must be >= -1: '" + tokens[5] + "'");
          image.correspondences.push_back(c);
        }
        result.push_back(std::move(image));
      }
    }
  } catch (const ParseError& e) {
    *error = e.what();
    return false;
  }
  *images = std::move(result);
  return true;
}

bool WriteCorrespondences(const std::vector<ImageCorrespondences>& images, const std::string& path,
                          std::string* error, const std::string& comment) {
  for (const ImageCorrespondences& image : images) {
    if (image.name.empty() || image.name.find_first_of(" \t\n\r") != std::string::npos) {
      *error = path + ": not written: image name is empty or has whitespace: '" + image.name + "'";
      return false;
    }
  }
  AtomicFile file(path);
  std::ostream& out = file.stream();
  if (WantBinary(path)) {
    out.write(kCorrespondencesMagic, 8);
    Put<uint64_t>(out, images.size());
    for (const ImageCorrespondences& image : images) {
      Put<uint32_t>(out, image.image_id);
      Put<uint32_t>(out, image.camera_id);
      Put<uint64_t>(out, image.name.size());
      out.write(image.name.data(), image.name.size());
      Put<uint64_t>(out, image.correspondences.size());
      for (const Correspondence2D3D& c : image.correspondences) {
        Put<double>(out, c.xy.x());
        Put<double>(out, c.xy.y());
        for (int k = 0; k < 3; ++k) Put<double>(out, c.xyz[k]);
        Put<int64_t>(out, c.point3D_id);
      }
    }
  } else {
    WriteHeader(out, comment);
    out << "# IMAGE IMAGE_ID CAMERA_ID NAME NUM_CORRESPONDENCES, then per correspondence: X Y PX PY PZ "
           "POINT3D_ID (pixels, world frame, -1 = unknown id)\n";
    for (const ImageCorrespondences& image : images) {
      out << "IMAGE " << image.image_id << ' ' << image.camera_id << ' ' << image.name << ' '
          << image.correspondences.size() << '\n';
      for (const Correspondence2D3D& c : image.correspondences) {
        out << D(c.xy.x()) << ' ' << D(c.xy.y()) << ' ' << D(c.xyz.x()) << ' ' << D(c.xyz.y()) << ' '
            << D(c.xyz.z()) << ' ' << c.point3D_id << '\n';
      }
    }
  }
  return Finish(&file, error);
}

// ------------------------------------------------------------------ poses

bool ReadPoses(const std::string& path, std::vector<ImagePose>* poses, std::string* error) {
  std::vector<ImagePose> result;
  try {
    RefuseEmptyFile(path);
    TextReader in(path);
    std::vector<std::string> tokens;
    std::set<image_t> seen_ids;
    while (in.NextTokens(&tokens)) {
      if (tokens[0] != "POSE") in.Fail("expected POSE, got '" + tokens[0] + "'");
      ExpectSize(in, tokens, 14,
                 "POSE line (POSE IMAGE_ID CAMERA_ID NAME STATUS NUM_INLIERS NUM_CORRESPONDENCES QW QX QY QZ TX TY TZ)");
      ImagePose pose;
      pose.image_id = ToImageId(in, tokens[1]);
      if (!seen_ids.insert(pose.image_id).second) in.Fail("image id " + tokens[1] + " has a second POSE line");
      pose.camera_id = ToCameraId(in, tokens[2]);
      pose.name = tokens[3];
      if (tokens[4] != "ok" && tokens[4] != "no_solution") {
        in.Fail("status must be ok or no_solution: '" + tokens[4] + "'");
      }
      pose.success = tokens[4] == "ok";
      const uint64_t num_inliers = in.ToUint(tokens[5], "number of inliers");
      pose.num_correspondences = ToIndex(in, tokens[6], "number of correspondences");
      double v[7];
      for (int k = 0; k < 7; ++k) v[k] = in.ToDouble(tokens[7 + k], "pose value");
      const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
      if (std::abs(q.norm() - 1) > 1e-2) in.Fail("quaternion is not unit: norm " + D(q.norm()));
      pose.cam_from_world = Rigid3d(UnitIfOff(q), Eigen::Vector3d(v[4], v[5], v[6]));
      in.ExpectTokens(&tokens, "CAMERA line");
      if (tokens[0] != "CAMERA" || tokens.size() < 4) in.Fail("expected CAMERA MODEL WIDTH HEIGHT PARAMS...");
      const auto model = CameraModelIdFromName(tokens[1]);
      if (!model) in.Fail("unknown camera model: '" + tokens[1] + "'");
      std::vector<double> params;
      for (size_t k = 4; k < tokens.size(); ++k) params.push_back(in.ToDouble(tokens[k], "camera param"));
      if (static_cast<int>(params.size()) != NumParamsOfModel(*model)) {
        in.Fail("camera model " + tokens[1] + " needs " + std::to_string(NumParamsOfModel(*model)) + " params, got " +
                std::to_string(params.size()));
      }
      pose.camera = Camera::Create(pose.camera_id, *model, in.ToUint(tokens[2], "width"),
                                   in.ToUint(tokens[3], "height"), params);
      in.ExpectTokens(&tokens, "INLIERS line");
      if (tokens[0] != "INLIERS") in.Fail("expected INLIERS, got '" + tokens[0] + "'");
      if (tokens.size() != num_inliers + 1) {
        in.Fail("expected " + std::to_string(num_inliers) + " inlier indices, got " + std::to_string(tokens.size() - 1));
      }
      for (size_t k = 1; k < tokens.size(); ++k) {
        const uint32_t idx = ToIndex(in, tokens[k], "inlier index");
        if (idx >= pose.num_correspondences) in.Fail("inlier index out of range: " + tokens[k]);
        pose.inliers.push_back(idx);
      }
      result.push_back(std::move(pose));
    }
  } catch (const ParseError& e) {
    *error = e.what();
    return false;
  } catch (const std::invalid_argument& e) {
    *error = path + ": " + e.what();
    return false;
  }
  *poses = std::move(result);
  return true;
}

bool WritePoses(const std::vector<ImagePose>& poses, const std::string& path, std::string* error,
                const std::string& comment) {
  AtomicFile file(path);
  std::ostream& out = file.stream();
  WriteHeader(out, comment);
  out << "# POSE IMAGE_ID CAMERA_ID NAME STATUS(ok|no_solution) NUM_INLIERS NUM_CORRESPONDENCES QW QX QY QZ TX TY TZ"
         " (cam_from_world)\n# CAMERA MODEL WIDTH HEIGHT PARAMS...\n# INLIERS IDX... (into the image's correspondences)\n";
  for (const ImagePose& pose : poses) {
    const Eigen::Quaterniond& q = pose.cam_from_world.rotation;
    const Eigen::Vector3d& t = pose.cam_from_world.translation;
    out << "POSE " << pose.image_id << ' ' << pose.camera_id << ' ' << pose.name << ' '
        << (pose.success ? "ok" : "no_solution") << ' ' << pose.inliers.size() << ' ' << pose.num_correspondences
        << ' ' << D(q.w()) << ' ' << D(q.x()) << ' ' << D(q.y()) << ' ' << D(q.z()) << ' ' << D(t.x()) << ' '
        << D(t.y()) << ' ' << D(t.z()) << '\n';
    out << "CAMERA " << pose.camera.ModelName() << ' ' << pose.camera.width << ' ' << pose.camera.height;
    for (double p : pose.camera.params) out << ' ' << D(p);
    out << "\nINLIERS";
    for (uint32_t idx : pose.inliers) out << ' ' << idx;
    out << '\n';
  }
  return Finish(&file, error);
}

}  // namespace mvg
