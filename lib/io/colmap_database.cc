#include "lib/io/colmap_database.h"

#include <sqlite3.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "lib/util/atomic_file.h"

namespace mvg {
namespace {

// COLMAP 3.8's CREATE statements (database.cc), so the file is what
// `colmap database_creator` makes.
constexpr const char* kSchema =
    "CREATE TABLE IF NOT EXISTS cameras   (camera_id            INTEGER  PRIMARY KEY AUTOINCREMENT  NOT NULL,"
    "    model                INTEGER                             NOT NULL,"
    "    width                INTEGER                             NOT NULL,"
    "    height               INTEGER                             NOT NULL,"
    "    params               BLOB,"
    "    prior_focal_length   INTEGER                             NOT NULL);"
    "CREATE TABLE IF NOT EXISTS images   (image_id   INTEGER  PRIMARY KEY AUTOINCREMENT  NOT NULL,"
    "    name       TEXT                                NOT NULL UNIQUE,"
    "    camera_id  INTEGER                             NOT NULL,"
    "    prior_qw   REAL,    prior_qx   REAL,    prior_qy   REAL,    prior_qz   REAL,"
    "    prior_tx   REAL,    prior_ty   REAL,    prior_tz   REAL,"
    "CONSTRAINT image_id_check CHECK(image_id >= 0 and image_id < 2147483647),"
    "FOREIGN KEY(camera_id) REFERENCES cameras(camera_id));"
    "CREATE UNIQUE INDEX IF NOT EXISTS index_name ON images(name);"
    "CREATE TABLE IF NOT EXISTS keypoints   (image_id  INTEGER  PRIMARY KEY  NOT NULL,"
    "    rows      INTEGER               NOT NULL,    cols      INTEGER               NOT NULL,"
    "    data      BLOB,FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);"
    "CREATE TABLE IF NOT EXISTS descriptors   (image_id  INTEGER  PRIMARY KEY  NOT NULL,"
    "    rows      INTEGER               NOT NULL,    cols      INTEGER               NOT NULL,"
    "    data      BLOB,FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);"
    "CREATE TABLE IF NOT EXISTS matches   (pair_id  INTEGER  PRIMARY KEY  NOT NULL,"
    "    rows     INTEGER               NOT NULL,    cols     INTEGER               NOT NULL,"
    "    data     BLOB);"
    "CREATE TABLE IF NOT EXISTS two_view_geometries   (pair_id  INTEGER  PRIMARY KEY  NOT NULL,"
    "    rows     INTEGER               NOT NULL,    cols     INTEGER               NOT NULL,"
    "    data     BLOB,    config   INTEGER               NOT NULL,"
    "    F        BLOB,    E        BLOB,    H        BLOB,    qvec     BLOB,    tvec     BLOB);";

struct DbError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct SqliteCloser {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StatementFinalizer {
  void operator()(sqlite3_stmt* stmt) const { sqlite3_finalize(stmt); }
};
using Statement = std::unique_ptr<sqlite3_stmt, StatementFinalizer>;

class Database {
 public:
  Database(const std::string& path, int flags) : path_(path) {
    sqlite3* db = nullptr;
    const int rc = sqlite3_open_v2(path.c_str(), &db, flags, nullptr);
    db_.reset(db);
    if (rc != SQLITE_OK) Fail(std::string("cannot open as SQLite database: ") + sqlite3_errstr(rc));
  }
  sqlite3* get() const { return db_.get(); }
  const std::string& path() const { return path_; }
  [[noreturn]] void Fail(const std::string& what) const { throw DbError(path_ + ": " + what); }
  void Check(int rc, const char* what) const {
    if (rc != SQLITE_OK && rc != SQLITE_DONE && rc != SQLITE_ROW) {
      Fail(std::string(what) + ": " + (db_ ? sqlite3_errmsg(db_.get()) : sqlite3_errstr(rc)));
    }
  }
  void Exec(const char* sql) const { Check(sqlite3_exec(db_.get(), sql, nullptr, nullptr, nullptr), sql); }
  Statement Prepare(const std::string& sql) const {
    sqlite3_stmt* stmt = nullptr;
    Check(sqlite3_prepare_v2(db_.get(), sql.c_str(), -1, &stmt, nullptr), sql.c_str());
    return Statement(stmt);
  }

 private:
  std::string path_;
  std::unique_ptr<sqlite3, SqliteCloser> db_;
};

// A blob column as a vector of T, checked against rows x cols.
template <typename T>
std::vector<T> ReadBlob(const Database& db, sqlite3_stmt* stmt, int column, int64_t rows, int64_t cols,
                        const std::string& where) {
  if (rows < 0 || cols < 0) db.Fail(where + ": negative rows or cols");
  const size_t count = static_cast<size_t>(rows) * static_cast<size_t>(cols);
  const int bytes = sqlite3_column_bytes(stmt, column);
  const void* data = sqlite3_column_blob(stmt, column);
  if (static_cast<size_t>(bytes) != count * sizeof(T)) {
    db.Fail(where + ": blob of " + std::to_string(bytes) + " bytes, expected " + std::to_string(rows) + " x " +
            std::to_string(cols) + " x " + std::to_string(sizeof(T)));
  }
  std::vector<T> values(count);
  if (count > 0) std::memcpy(values.data(), data, count * sizeof(T));
  return values;
}

// A fixed-size matrix blob (F, E, H, qvec, tvec): NULL or empty reads as
// zeros, COLMAP writes them for every geometry.
template <int N>
std::array<double, N> ReadFixedBlob(const Database& db, sqlite3_stmt* stmt, int column, const std::string& where) {
  std::array<double, N> values{};
  const int bytes = sqlite3_column_bytes(stmt, column);
  if (bytes == 0) return values;
  if (bytes != N * static_cast<int>(sizeof(double))) {
    db.Fail(where + ": blob of " + std::to_string(bytes) + " bytes, expected " + std::to_string(N) + " float64");
  }
  std::memcpy(values.data(), sqlite3_column_blob(stmt, column), sizeof(values));
  return values;
}

Eigen::Matrix3d RowMajor(const std::array<double, 9>& m) {
  Eigen::Matrix3d result;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) result(r, c) = m[3 * r + c];
  return result;
}

std::vector<FeatureMatch> MatchesFromBlob(const std::vector<uint32_t>& data) {
  std::vector<FeatureMatch> matches(data.size() / 2);
  for (size_t i = 0; i < matches.size(); ++i) matches[i] = {data[2 * i], data[2 * i + 1]};
  return matches;
}

std::string PairName(uint64_t pair_id) {
  const auto [id1, id2] = ColmapPairIdToImages(pair_id);
  return "pair_id " + std::to_string(pair_id) + " (images " + std::to_string(id1) + ", " + std::to_string(id2) + ")";
}

void ReadCameras(const Database& db, ColmapDatabase* out) {
  Statement stmt = db.Prepare("SELECT camera_id, model, width, height, params, prior_focal_length FROM cameras "
                              "ORDER BY camera_id");
  int rc;
  while ((rc = sqlite3_step(stmt.get())) == SQLITE_ROW) {
    const int64_t id = sqlite3_column_int64(stmt.get(), 0);
    const std::string where = "cameras camera_id " + std::to_string(id);
    const int model = sqlite3_column_int(stmt.get(), 1);
    const std::optional<CameraModelId> model_id = CameraModelIdFromInt(model);
    if (!model_id) db.Fail(where + ": unknown camera model " + std::to_string(model));
    const int64_t width = sqlite3_column_int64(stmt.get(), 2), height = sqlite3_column_int64(stmt.get(), 3);
    if (width <= 0 || height <= 0) db.Fail(where + ": non-positive size");
    const int bytes = sqlite3_column_bytes(stmt.get(), 4);
    std::vector<double> params = ReadBlob<double>(db, stmt.get(), 4, bytes / 8, 1, where + " params");
    if (static_cast<int>(params.size()) != NumParamsOfModel(*model_id)) {
      db.Fail(where + ": " + std::to_string(params.size()) + " params for " + CameraModelName(*model_id) +
              ", expected " + std::to_string(NumParamsOfModel(*model_id)));
    }
    Camera camera = Camera::Create(static_cast<camera_t>(id), *model_id, static_cast<uint64_t>(width),
                                   static_cast<uint64_t>(height), std::move(params));
    const std::string problem = camera.Validate();
    if (!problem.empty()) db.Fail(where + ": " + problem);
    out->cameras[camera.camera_id] = std::move(camera);
    if (sqlite3_column_int(stmt.get(), 5) != 0) out->cameras_with_prior_focal_length.insert(static_cast<camera_t>(id));
  }
  db.Check(rc, "reading cameras");
}

void ReadImages(const Database& db, ColmapDatabase* out) {
  Statement stmt = db.Prepare("SELECT image_id, name, camera_id FROM images ORDER BY image_id");
  int rc;
  while ((rc = sqlite3_step(stmt.get())) == SQLITE_ROW) {
    ImageKeypoints image;
    image.image_id = static_cast<image_t>(sqlite3_column_int64(stmt.get(), 0));
    const unsigned char* name = sqlite3_column_text(stmt.get(), 1);
    image.name = name ? reinterpret_cast<const char*>(name) : "";
    image.camera_id = static_cast<camera_t>(sqlite3_column_int64(stmt.get(), 2));
    if (!out->cameras.count(image.camera_id)) {
      db.Fail("images image_id " + std::to_string(image.image_id) + ": unknown camera_id " +
              std::to_string(image.camera_id));
    }
    out->features.images[image.image_id] = std::move(image);
  }
  db.Check(rc, "reading images");
}

ImageKeypoints& ImageOf(const Database& db, ColmapDatabase* out, int64_t image_id, const std::string& table) {
  const auto it = out->features.images.find(static_cast<image_t>(image_id));
  if (it == out->features.images.end()) {
    db.Fail(table + " image_id " + std::to_string(image_id) + ": no such image");
  }
  return it->second;
}

void ReadKeypoints(const Database& db, ColmapDatabase* out) {
  Statement stmt = db.Prepare("SELECT image_id, rows, cols, data FROM keypoints ORDER BY image_id");
  int rc;
  while ((rc = sqlite3_step(stmt.get())) == SQLITE_ROW) {
    const int64_t id = sqlite3_column_int64(stmt.get(), 0);
    const std::string where = "keypoints image_id " + std::to_string(id);
    ImageKeypoints& image = ImageOf(db, out, id, "keypoints");
    const int64_t rows = sqlite3_column_int64(stmt.get(), 1), cols = sqlite3_column_int64(stmt.get(), 2);
    if (rows > 0 && cols != 2 && cols != 4 && cols != 6) {
      db.Fail(where + ": " + std::to_string(cols) + " columns, expected 2, 4 or 6");
    }
    const std::vector<float> data = ReadBlob<float>(db, stmt.get(), 3, rows, cols, where);
    image.has_shape = rows > 0 && cols > 2;
    image.keypoints.resize(static_cast<size_t>(rows));
    for (int64_t i = 0; i < rows; ++i) {
      const float* row = data.data() + i * cols;
      Keypoint& keypoint = image.keypoints[i];
      keypoint.xy = Eigen::Vector2d(row[0], row[1]);
      if (cols == 4) {
        keypoint.scale = row[2];
        keypoint.orientation = row[3];
      } else if (cols == 6) {
        // FeatureKeypoint::ComputeScale / ComputeOrientation of COLMAP.
        const double a11 = row[2], a12 = row[3], a21 = row[4], a22 = row[5];
        keypoint.scale = 0.5 * (std::hypot(a11, a21) + std::hypot(a12, a22));
        keypoint.orientation = std::atan2(a21, a11);
      }
    }
  }
  db.Check(rc, "reading keypoints");
}

void ReadDescriptors(const Database& db, ColmapDatabase* out) {
  Statement stmt = db.Prepare("SELECT image_id, rows, cols, data FROM descriptors ORDER BY image_id");
  int rc;
  while ((rc = sqlite3_step(stmt.get())) == SQLITE_ROW) {
    const int64_t id = sqlite3_column_int64(stmt.get(), 0);
    const std::string where = "descriptors image_id " + std::to_string(id);
    ImageKeypoints& image = ImageOf(db, out, id, "descriptors");
    const int64_t rows = sqlite3_column_int64(stmt.get(), 1), cols = sqlite3_column_int64(stmt.get(), 2);
    if (rows == 0) continue;
    if (rows != static_cast<int64_t>(image.keypoints.size())) {
      db.Fail(where + ": " + std::to_string(rows) + " descriptors for " + std::to_string(image.keypoints.size()) +
              " keypoints");
    }
    image.descriptors = ReadBlob<uint8_t>(db, stmt.get(), 3, rows, cols, where);
    image.descriptor_dim = static_cast<uint32_t>(cols);
  }
  db.Check(rc, "reading descriptors");
}

// Checks a pair's ids and match indices against the images read so far.
void CheckPair(const Database& db, const ColmapDatabase& out, const std::string& where, image_t id1, image_t id2,
               const std::vector<FeatureMatch>& matches) {
  const auto it1 = out.features.images.find(id1), it2 = out.features.images.find(id2);
  if (it1 == out.features.images.end() || it2 == out.features.images.end()) db.Fail(where + ": unknown image");
  for (size_t i = 0; i < matches.size(); ++i) {
    if (matches[i].point2D_idx1 >= it1->second.keypoints.size() ||
        matches[i].point2D_idx2 >= it2->second.keypoints.size()) {
      db.Fail(where + ": match " + std::to_string(i) + " (" + std::to_string(matches[i].point2D_idx1) + ", " +
              std::to_string(matches[i].point2D_idx2) + ") out of range of " +
              std::to_string(it1->second.keypoints.size()) + " and " +
              std::to_string(it2->second.keypoints.size()) + " keypoints");
    }
  }
}

// The columns pair_id, rows, cols, data shared by matches and
// two_view_geometries, checked; returns the row's name for messages.
std::string ReadPairRow(const Database& db, sqlite3_stmt* stmt, const std::string& table, const ColmapDatabase& out,
                        image_t* image_id1, image_t* image_id2, std::vector<FeatureMatch>* matches) {
  const uint64_t pair_id = static_cast<uint64_t>(sqlite3_column_int64(stmt, 0));
  const std::string where = table + " " + PairName(pair_id);
  const int64_t rows = sqlite3_column_int64(stmt, 1), cols = sqlite3_column_int64(stmt, 2);
  if (rows > 0 && cols != 2) db.Fail(where + ": " + std::to_string(cols) + " columns, expected 2");
  std::tie(*image_id1, *image_id2) = ColmapPairIdToImages(pair_id);
  *matches = MatchesFromBlob(ReadBlob<uint32_t>(db, stmt, 3, rows, rows > 0 ? 2 : cols, where));
  CheckPair(db, out, where, *image_id1, *image_id2, *matches);
  return where;
}

void ReadMatches(const Database& db, ColmapDatabase* out) {
  Statement stmt = db.Prepare("SELECT pair_id, rows, cols, data FROM matches ORDER BY pair_id");
  int rc;
  while ((rc = sqlite3_step(stmt.get())) == SQLITE_ROW) {
    ImagePairMatches pair;
    ReadPairRow(db, stmt.get(), "matches", *out, &pair.image_id1, &pair.image_id2, &pair.matches);
    out->features.pairs.push_back(std::move(pair));
  }
  db.Check(rc, "reading matches");
}

void ReadGeometries(const Database& db, ColmapDatabase* out) {
  Statement stmt = db.Prepare("SELECT pair_id, rows, cols, data, config, F, E, H, qvec, tvec "
                              "FROM two_view_geometries ORDER BY pair_id");
  int rc;
  while ((rc = sqlite3_step(stmt.get())) == SQLITE_ROW) {
    TwoViewGeometry geometry;
    const std::string where = ReadPairRow(db, stmt.get(), "two_view_geometries", *out, &geometry.image_id1,
                                          &geometry.image_id2, &geometry.inlier_matches);
    const int config = sqlite3_column_int(stmt.get(), 4);
    if (config < 0 || config > static_cast<int>(TwoViewConfig::kMultiple)) {
      db.Fail(where + ": unknown config " + std::to_string(config));
    }
    geometry.config = static_cast<TwoViewConfig>(config);
    geometry.F = RowMajor(ReadFixedBlob<9>(db, stmt.get(), 5, where + " F"));
    geometry.E = RowMajor(ReadFixedBlob<9>(db, stmt.get(), 6, where + " E"));
    geometry.H = RowMajor(ReadFixedBlob<9>(db, stmt.get(), 7, where + " H"));
    const std::array<double, 4> q = ReadFixedBlob<4>(db, stmt.get(), 8, where + " qvec");
    const std::array<double, 3> t = ReadFixedBlob<3>(db, stmt.get(), 9, where + " tvec");
    Eigen::Quaterniond rotation(q[0], q[1], q[2], q[3]);
    rotation = rotation.norm() > 0 ? rotation.normalized() : Eigen::Quaterniond::Identity();
    geometry.cam2_from_cam1 = Rigid3d(rotation, Eigen::Vector3d(t[0], t[1], t[2]));
    out->geometries.push_back(std::move(geometry));
  }
  db.Check(rc, "reading two_view_geometries");
}

void BindBlob(const Database& db, sqlite3_stmt* stmt, int column, const void* data, size_t bytes) {
  // An empty blob is bound as a zero-length blob, not NULL, as COLMAP does.
  static const char kEmpty = 0;
  db.Check(sqlite3_bind_blob64(stmt, column, bytes > 0 ? data : &kEmpty, bytes, SQLITE_TRANSIENT), "bind blob");
}

void Step(const Database& db, sqlite3_stmt* stmt, const std::string& what) {
  const int rc = sqlite3_step(stmt);
  if (rc != SQLITE_DONE) db.Fail(what + ": " + sqlite3_errmsg(db.get()));
  sqlite3_reset(stmt);
  sqlite3_clear_bindings(stmt);
}

std::vector<uint32_t> MatchesBlob(const std::vector<FeatureMatch>& matches, bool swap) {
  std::vector<uint32_t> data(2 * matches.size());
  for (size_t i = 0; i < matches.size(); ++i) {
    data[2 * i] = swap ? matches[i].point2D_idx2 : matches[i].point2D_idx1;
    data[2 * i + 1] = swap ? matches[i].point2D_idx1 : matches[i].point2D_idx2;
  }
  return data;
}

std::array<double, 9> RowMajorBlob(const Eigen::Matrix3d& m) {
  std::array<double, 9> values;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) values[3 * r + c] = m(r, c);
  return values;
}

void WriteTables(const Database& db, const ColmapDatabase& database) {
  db.Exec(kSchema);
  db.Exec("BEGIN TRANSACTION");
  {
    Statement stmt = db.Prepare("INSERT INTO cameras(camera_id, model, width, height, params, prior_focal_length) "
                                "VALUES(?, ?, ?, ?, ?, ?)");
    for (const auto& [id, camera] : database.cameras) {
      sqlite3_bind_int64(stmt.get(), 1, id);
      sqlite3_bind_int64(stmt.get(), 2, static_cast<int>(camera.model_id));
      sqlite3_bind_int64(stmt.get(), 3, static_cast<sqlite3_int64>(camera.width));
      sqlite3_bind_int64(stmt.get(), 4, static_cast<sqlite3_int64>(camera.height));
      BindBlob(db, stmt.get(), 5, camera.params.data(), camera.params.size() * sizeof(double));
      sqlite3_bind_int64(stmt.get(), 6, database.cameras_with_prior_focal_length.count(id) ? 1 : 0);
      Step(db, stmt.get(), "camera " + std::to_string(id));
    }
  }
  {
    Statement image_stmt = db.Prepare("INSERT INTO images(image_id, name, camera_id) VALUES(?, ?, ?)");
    Statement keypoint_stmt = db.Prepare("INSERT INTO keypoints(image_id, rows, cols, data) VALUES(?, ?, ?, ?)");
    Statement descriptor_stmt =
        db.Prepare("INSERT INTO descriptors(image_id, rows, cols, data) VALUES(?, ?, ?, ?)");
    for (const auto& [id, image] : database.features.images) {
      const std::string where = "image " + std::to_string(id) + " (" + image.name + ")";
      sqlite3_bind_int64(image_stmt.get(), 1, id);
      sqlite3_bind_text(image_stmt.get(), 2, image.name.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_int64(image_stmt.get(), 3, image.camera_id);
      Step(db, image_stmt.get(), where);

      const int cols = image.has_shape ? 4 : 2;
      std::vector<float> data;
      data.reserve(image.keypoints.size() * cols);
      for (const Keypoint& keypoint : image.keypoints) {
        data.push_back(static_cast<float>(keypoint.xy.x()));
        data.push_back(static_cast<float>(keypoint.xy.y()));
        if (image.has_shape) {
          data.push_back(static_cast<float>(keypoint.scale));
          data.push_back(static_cast<float>(keypoint.orientation));
        }
      }
      sqlite3_bind_int64(keypoint_stmt.get(), 1, id);
      sqlite3_bind_int64(keypoint_stmt.get(), 2, static_cast<sqlite3_int64>(image.keypoints.size()));
      sqlite3_bind_int64(keypoint_stmt.get(), 3, cols);
      BindBlob(db, keypoint_stmt.get(), 4, data.data(), data.size() * sizeof(float));
      Step(db, keypoint_stmt.get(), where + " keypoints");

      // COLMAP's mapper needs no descriptors; images without them get no row.
      if (image.descriptor_dim == 0) continue;
      sqlite3_bind_int64(descriptor_stmt.get(), 1, id);
      sqlite3_bind_int64(descriptor_stmt.get(), 2, static_cast<sqlite3_int64>(image.keypoints.size()));
      sqlite3_bind_int64(descriptor_stmt.get(), 3, image.descriptor_dim);
      BindBlob(db, descriptor_stmt.get(), 4, image.descriptors.data(), image.descriptors.size());
      Step(db, descriptor_stmt.get(), where + " descriptors");
    }
  }
  {
    Statement stmt = db.Prepare("INSERT INTO matches(pair_id, rows, cols, data) VALUES(?, ?, ?, ?)");
    for (const ImagePairMatches& pair : database.features.pairs) {
      const bool swap = pair.image_id1 > pair.image_id2;
      const std::vector<uint32_t> data = MatchesBlob(pair.matches, swap);
      sqlite3_bind_int64(stmt.get(), 1, static_cast<sqlite3_int64>(ColmapPairId(pair.image_id1, pair.image_id2)));
      sqlite3_bind_int64(stmt.get(), 2, static_cast<sqlite3_int64>(pair.matches.size()));
      sqlite3_bind_int64(stmt.get(), 3, 2);
      BindBlob(db, stmt.get(), 4, data.data(), data.size() * sizeof(uint32_t));
      Step(db, stmt.get(),
           "matches of images " + std::to_string(pair.image_id1) + ", " + std::to_string(pair.image_id2));
    }
  }
  {
    Statement stmt = db.Prepare("INSERT INTO two_view_geometries(pair_id, rows, cols, data, config, F, E, H, qvec, "
                                "tvec) VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
    for (const TwoViewGeometry& geometry : database.geometries) {
      const std::string where =
          "geometry of images " + std::to_string(geometry.image_id1) + ", " + std::to_string(geometry.image_id2);
      const auto it1 = database.features.images.find(geometry.image_id1);
      const auto it2 = database.features.images.find(geometry.image_id2);
      if (it1 == database.features.images.end() || it2 == database.features.images.end()) {
        db.Fail(where + ": unknown image");
      }
      for (const FeatureMatch& match : geometry.inlier_matches) {
        if (match.point2D_idx1 >= it1->second.keypoints.size() ||
            match.point2D_idx2 >= it2->second.keypoints.size()) {
          db.Fail(where + ": inlier (" + std::to_string(match.point2D_idx1) + ", " +
                  std::to_string(match.point2D_idx2) + ") out of range");
        }
      }
      // COLMAP stores the pair with the smaller id first (TwoViewGeometry::Invert).
      const bool swap = geometry.image_id1 > geometry.image_id2;
      Eigen::Matrix3d F = geometry.F, E = geometry.E, H = geometry.H;
      Rigid3d cam2_from_cam1 = geometry.cam2_from_cam1;
      if (swap) {
        F.transposeInPlace();
        E.transposeInPlace();
        if (H.determinant() != 0) H = H.inverse().eval();
        cam2_from_cam1 = cam2_from_cam1.Inverse();
      }
      const std::vector<uint32_t> data = MatchesBlob(geometry.inlier_matches, swap);
      const std::array<double, 9> f = RowMajorBlob(F), e = RowMajorBlob(E), h = RowMajorBlob(H);
      const Eigen::Quaterniond& q = cam2_from_cam1.rotation;
      const std::array<double, 4> qvec = {q.w(), q.x(), q.y(), q.z()};
      const Eigen::Vector3d& t = cam2_from_cam1.translation;
      const std::array<double, 3> tvec = {t.x(), t.y(), t.z()};
      sqlite3_bind_int64(stmt.get(), 1,
                         static_cast<sqlite3_int64>(ColmapPairId(geometry.image_id1, geometry.image_id2)));
      sqlite3_bind_int64(stmt.get(), 2, static_cast<sqlite3_int64>(geometry.inlier_matches.size()));
      sqlite3_bind_int64(stmt.get(), 3, 2);
      BindBlob(db, stmt.get(), 4, data.data(), data.size() * sizeof(uint32_t));
      sqlite3_bind_int64(stmt.get(), 5, static_cast<int>(geometry.config));
      BindBlob(db, stmt.get(), 6, f.data(), sizeof(f));
      BindBlob(db, stmt.get(), 7, e.data(), sizeof(e));
      BindBlob(db, stmt.get(), 8, h.data(), sizeof(h));
      BindBlob(db, stmt.get(), 9, qvec.data(), sizeof(qvec));
      BindBlob(db, stmt.get(), 10, tvec.data(), sizeof(tvec));
      Step(db, stmt.get(), where);
    }
  }
  db.Exec("COMMIT");
}

}  // namespace

uint64_t ColmapPairId(image_t image_id1, image_t image_id2) {
  if (image_id1 > image_id2) std::swap(image_id1, image_id2);
  return kColmapMaxNumImages * image_id1 + image_id2;
}

std::pair<image_t, image_t> ColmapPairIdToImages(uint64_t pair_id) {
  return {static_cast<image_t>(pair_id / kColmapMaxNumImages), static_cast<image_t>(pair_id % kColmapMaxNumImages)};
}

bool ReadColmapDatabase(const std::string& path, ColmapDatabase* database, std::string* error) {
  ColmapDatabase result;
  try {
    if (access(path.c_str(), R_OK) != 0) throw DbError(path + ": cannot read file");
    NoteInputFile(path);
    Database db(path, SQLITE_OPEN_READONLY);
    ReadCameras(db, &result);
    ReadImages(db, &result);
    ReadKeypoints(db, &result);
    ReadDescriptors(db, &result);
    ReadMatches(db, &result);
    ReadGeometries(db, &result);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  *database = std::move(result);
  return true;
}

bool WriteColmapDatabase(const ColmapDatabase& database, const std::string& path, std::string* error) {
  std::string problem = database.features.Validate();
  for (const auto& [id, image] : database.features.images) {
    if (!problem.empty()) break;
    if (!database.cameras.count(image.camera_id)) {
      problem = "image " + std::to_string(id) + " (" + image.name + ") has camera " +
                std::to_string(image.camera_id) + ", which is not among the cameras";
    } else if (id >= kColmapMaxNumImages) {
      problem = "image id " + std::to_string(id) + " does not fit COLMAP's ids (< 2147483647)";
    }
  }
  for (const auto& [id, camera] : database.cameras) {
    if (!problem.empty()) break;
    const std::string camera_problem = camera.Validate();
    if (!camera_problem.empty()) problem = "camera " + std::to_string(id) + ": " + camera_problem;
  }
  if (!problem.empty()) {
    *error = path + ": " + problem;
    return false;
  }
  // Written by SQLite into an AtomicFile's temporary file (PATH.tmp.PID.N,
  // removed on interrupt, its journal too), committed like every other output:
  // inside the tool's OutputTransaction the database appears with the run's
  // other outputs or not at all.
  try {
    AtomicFile file(path);
    if (!file.ok()) throw DbError("cannot create " + file.temp_path() + ": " + std::strerror(errno));
    {
      Database db(file.temp_path(), SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
      WriteTables(db, database);
    }
    std::string commit_error;
    if (!file.Commit(&commit_error)) throw DbError(commit_error);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  return true;
}

FeatureMatches VerifiedMatches(const ColmapDatabase& database) {
  FeatureMatches verified;
  verified.images = database.features.images;
  for (const TwoViewGeometry& geometry : database.geometries) {
    if (geometry.inlier_matches.empty()) continue;
    verified.pairs.push_back({geometry.image_id1, geometry.image_id2, geometry.inlier_matches});
  }
  return verified;
}

}  // namespace mvg
