#include "synth/ground_truth.h"

#include <sstream>

#include "lib/util/atomic_file.h"
#include "lib/util/text.h"
#include "synth/procedural.h"

namespace mvg::synth {

std::vector<SurfaceSample> SampleVisibleSurface(const ViewTruth& view, const std::vector<uint8_t>& rgb,
                                                size_t view_index, const TrackOptions& options) {
  SceneRng rng((options.seed * 0x9e3779b97f4a7c15ull + 0x7472616b) ^ ((view_index + 1) * 0xd1b54a32d192ed03ull));
  std::vector<SurfaceSample> samples;
  const int width = static_cast<int>(view.camera.width), height = static_cast<int>(view.camera.height);
  // A bounded number of draws: views that see little give fewer candidates.
  for (int attempt = 0; attempt < 4 * options.points_per_view &&
                        static_cast<int>(samples.size()) < options.points_per_view;
       ++attempt) {
    // Pixel centres, where the depth is exact (no interpolation).
    const int row = rng.UniformInt(0, height - 1), col = rng.UniformInt(0, width - 1);
    const Eigen::Vector2d xy(col + 0.5, row + 0.5);
    const std::optional<Eigen::Vector3d> point = UnprojectPixel(view, xy, options.visibility_tolerance);
    if (!point) continue;
    SurfaceSample sample;
    sample.point_in_world = *point;
    const size_t p = (static_cast<size_t>(xy.y()) * width + static_cast<size_t>(xy.x())) * 3;
    sample.color = {rgb[p], rgb[p + 1], rgb[p + 2]};
    samples.push_back(sample);
  }
  return samples;
}

void ObserveSamples(const ViewTruth& view, image_t image_id, const std::vector<SurfaceSample>& samples,
                    const TrackOptions& options,
                    std::vector<std::vector<std::pair<image_t, Eigen::Vector2d>>>* observations) {
  observations->resize(samples.size());
  for (size_t c = 0; c < samples.size(); ++c) {
    Eigen::Vector2d xy;
    if (PointVisible(view, samples[c].point_in_world, options.visibility_tolerance, &xy)) {
      (*observations)[c].emplace_back(image_id, xy);
    }
  }
}

void AddTracks(const std::vector<SurfaceSample>& samples,
               const std::vector<std::vector<std::pair<image_t, Eigen::Vector2d>>>& observations,
               const TrackOptions& options, Reconstruction* reconstruction) {
  for (size_t c = 0; c < samples.size(); ++c) {
    if (static_cast<int>(observations[c].size()) < std::max(1, options.min_track_length)) continue;
    std::vector<TrackElement> track;
    for (const auto& [image_id, xy] : observations[c]) {
      Image& image = reconstruction->images.at(image_id);
      Point2D point2D;
      point2D.xy = xy;
      track.push_back({image_id, static_cast<point2D_t>(image.points2D.size())});
      image.points2D.push_back(point2D);
    }
    const point3D_t id = reconstruction->AddPoint3D(samples[c].point_in_world, track, samples[c].color);
    reconstruction->points3D[id].error = 0;  // Exact projections.
  }
}

CornerView ProjectCorners(const PlacedTarget& target, const Camera& camera,
                          const Rigid3d& cam_from_world) {
  const BoardSpec& board = target.board;
  CornerView view;
  view.cam_from_target = cam_from_world * target.target_from_world.Inverse();
  const std::vector<Eigen::Vector3d> corners = board.CornerPoints();
  const size_t corners_per_face = static_cast<size_t>(board.CornerCols()) * board.CornerRows();
  // Of several boards, only those seen from the front (the ray goes into the
  // board, along its +z): each face's +z in the camera, once per view.
  std::vector<Eigen::Vector3d> into_face_in_cam;
  if (board.NumFaces() > 1) {
    for (int f = 0; f < board.NumFaces(); ++f) {
      into_face_in_cam.push_back(view.cam_from_target.rotation *
                                 (board.TargetFromFace(f).rotation * Eigen::Vector3d::UnitZ()));
    }
  }
  for (size_t k = 0; k < corners.size(); ++k) {
    const Eigen::Vector3d point_in_cam = view.cam_from_target * corners[k];
    if (!(point_in_cam.z() > 0)) continue;
    if (!into_face_in_cam.empty() && !(point_in_cam.dot(into_face_in_cam[k / corners_per_face]) > 0)) continue;
    const std::optional<Eigen::Vector2d> xy = camera.ImgFromCam(point_in_cam);
    if (!xy || xy->x() < 0 || xy->y() < 0 || xy->x() >= camera.width || xy->y() >= camera.height) continue;
    view.corners.push_back({static_cast<int>(k), *xy});
  }
  return view;
}

namespace {
std::string PoseText(const Rigid3d& b_from_a) {
  const Eigen::Quaterniond& q = b_from_a.rotation;
  const Eigen::Vector3d& t = b_from_a.translation;
  std::string s;
  for (double v : {q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()}) s += " " + FormatDouble(v);
  return s;
}
}  // namespace

bool WriteCornerTruth(const std::string& path, const CornerTruth& truth, const std::string& comment,
                      std::string* error) {
  std::ostringstream out;
  if (!comment.empty()) out << "# " << comment << "\n";
  out << "# Chessboard corner truth (docs/render.md).\n"
         "# BOARD COLS ROWS SQUARE: inner corners along the target's x and y, square side in metres;\n"
         "#   corner (i, j) is at (i * SQUARE, j * SQUARE, 0) in the target frame, CORNER_ID = j * COLS + i.\n"
         "# TARGET_FROM_WORLD QW QX QY QZ TX TY TZ (quaternion w first).\n"
         "# VIEW IMAGE_ID NAME QW QX QY QZ TX TY TZ NUM_CORNERS: cam_from_target, then NUM_CORNERS lines\n"
         "#   CORNER_ID X Y in pixels, COLMAP convention (top-left image corner (0, 0), first pixel\n"
         "#   centre (0.5, 0.5)); only corners in front of the camera and inside the image.\n";
  const BoardSpec& board = truth.target.board;
  out << "BOARD " << board.CornerCols() << " " << board.CornerRows() << " " << FormatDouble(board.Square()) << "\n";
  if (board.IsCharuco()) {
    out << "# CHARUCO MARKER DICT: a ChArUco board of COLS + 1 by ROWS + 1 squares, marker side in metres,\n"
           "#   OpenCV dictionary; CORNER_ID is then its ChArUco corner id.\n";
    out << "CHARUCO " << FormatDouble(board.charuco.marker) << " " << board.charuco.dictionary_name << "\n";
  }
  if (board.NumFaces() > 1) {
    out << "# FACE QW QX QY QZ TX TY TZ, one a board of several (the ChArUco cube): target_from_face of\n"
           "#   board f = 0, 1, ...; its corner (i, j) is target_from_face * (i * SQUARE, j * SQUARE, 0),\n"
           "#   CORNER_ID = f * COLS * ROWS + j * COLS + i, its marker ids start at f * (COLS + 1) * (ROWS + 1) / 2.\n";
    for (int f = 0; f < board.NumFaces(); ++f) out << "FACE" << PoseText(board.TargetFromFace(f)) << "\n";
  }
  out << "TARGET_FROM_WORLD" << PoseText(truth.target.target_from_world) << "\n";
  for (const CornerView& view : truth.views) {
    out << "VIEW " << view.image_id << " " << view.name << PoseText(view.cam_from_target) << " "
        << view.corners.size() << "\n";
    for (const CornerObservation& corner : view.corners) {
      out << corner.corner_id << " " << FormatDouble(corner.xy.x()) << " " << FormatDouble(corner.xy.y()) << "\n";
    }
  }
  return WriteFileAtomic(path, out.str(), error);
}

bool ReadCornerTruth(const std::string& path, CornerTruth* truth, std::string* error) {
  try {
    TextReader reader(path);
    std::vector<std::string> tokens;
    *truth = CornerTruth();
    const auto read_pose = [&](const std::vector<std::string>& t, size_t first) {
      const Eigen::Quaterniond q(reader.ToDouble(t[first], "QW"), reader.ToDouble(t[first + 1], "QX"),
                                 reader.ToDouble(t[first + 2], "QY"), reader.ToDouble(t[first + 3], "QZ"));
      if (!(q.norm() > 0)) reader.Fail("zero quaternion");
      return Rigid3d(q.normalized(), Eigen::Vector3d(reader.ToDouble(t[first + 4], "TX"),
                                                     reader.ToDouble(t[first + 5], "TY"),
                                                     reader.ToDouble(t[first + 6], "TZ")));
    };
    reader.ExpectTokens(&tokens, "BOARD line");
    if (tokens.size() != 4 || tokens[0] != "BOARD") reader.Fail("expected 'BOARD COLS ROWS SQUARE'");
    BoardSpec& board = truth->target.board;
    const int64_t cols = reader.ToInt(tokens[1], "COLS"), rows = reader.ToInt(tokens[2], "ROWS");
    const double square = reader.ToDouble(tokens[3], "SQUARE");
    if (cols < 1 || rows < 1 || cols > 10000 || rows > 10000 || !(square > 0) || !std::isfinite(square)) {
      reader.Fail("board must have COLS and ROWS in [1, 10000] and a positive SQUARE");
    }
    board.kind = BoardSpec::Kind::kChessboard;
    board.chessboard = ChessboardSpec{static_cast<int>(cols), static_cast<int>(rows), square};
    reader.ExpectTokens(&tokens, "TARGET_FROM_WORLD line");
    if (!tokens.empty() && tokens[0] == "CHARUCO") {
      if (tokens.size() != 3) reader.Fail("expected 'CHARUCO MARKER DICT'");
      CharucoSpec& charuco = board.charuco;
      charuco.squares_x = static_cast<int>(cols) + 1;
      charuco.squares_y = static_cast<int>(rows) + 1;
      charuco.square = square;
      charuco.marker = reader.ToDouble(tokens[1], "MARKER");
      if (!(charuco.marker > 0) || !(charuco.marker < square)) {
        reader.Fail("MARKER must be positive and smaller than SQUARE");
      }
      const std::optional<int> dictionary = CharucoDictionaryFromName(tokens[2], &charuco.dictionary_name);
      if (!dictionary) reader.Fail("unknown ChArUco dictionary: " + tokens[2]);
      charuco.dictionary = *dictionary;
      board.kind = BoardSpec::Kind::kCharuco;
      reader.ExpectTokens(&tokens, "TARGET_FROM_WORLD line");
    }
    // FACE lines: the ChArUco cube's three faces, as lib/calib/target.h lays them out.
    std::vector<Rigid3d> faces;
    while (!tokens.empty() && tokens[0] == "FACE") {
      if (tokens.size() != 8) reader.Fail("expected 'FACE QW QX QY QZ TX TY TZ'");
      faces.push_back(read_pose(tokens, 1));
      reader.ExpectTokens(&tokens, "TARGET_FROM_WORLD line");
    }
    if (!faces.empty()) {
      if (board.kind != BoardSpec::Kind::kCharuco || faces.size() != CharucoCubeSpec::kNumFaces) {
        reader.Fail("FACE lines describe the ChArUco cube: a CHARUCO line and 3 FACE lines");
      }
      board.kind = BoardSpec::Kind::kCharucoCube;
      for (int f = 0; f < board.NumFaces(); ++f) {
        const Rigid3d expected = board.TargetFromFace(f);
        if (faces[f].rotation.angularDistance(expected.rotation) > 1e-9 ||
            (faces[f].translation - expected.translation).norm() > 1e-9 * square) {
          reader.Fail("FACE " + std::to_string(f) + " is not the ChArUco cube's face " + std::to_string(f));
        }
      }
    }
    if (tokens.size() != 8 || tokens[0] != "TARGET_FROM_WORLD") reader.Fail("expected 'TARGET_FROM_WORLD QW QX QY QZ TX TY TZ'");
    truth->target.target_from_world = read_pose(tokens, 1);
    const int num_corners = board.NumCorners();
    while (reader.NextTokens(&tokens)) {
      if (tokens.size() != 11 || tokens[0] != "VIEW") reader.Fail("expected 'VIEW IMAGE_ID NAME QW QX QY QZ TX TY TZ NUM_CORNERS'");
      CornerView view;
      view.image_id = static_cast<image_t>(reader.ToUint(tokens[1], "IMAGE_ID"));
      view.name = tokens[2];
      view.cam_from_target = read_pose(tokens, 3);
      const uint64_t n = reader.ToUint(tokens[10], "NUM_CORNERS");
      if (n > static_cast<uint64_t>(num_corners)) reader.Fail("NUM_CORNERS exceeds COLS * ROWS");
      for (uint64_t k = 0; k < n; ++k) {
        reader.ExpectTokens(&tokens, "corner line 'CORNER_ID X Y'");
        if (tokens.size() != 3) reader.Fail("expected 'CORNER_ID X Y'");
        CornerObservation corner;
        const int64_t id = reader.ToInt(tokens[0], "CORNER_ID");
        if (id < 0 || id >= num_corners) reader.Fail("CORNER_ID out of range: " + tokens[0]);
        corner.corner_id = static_cast<int>(id);
        corner.xy = Eigen::Vector2d(reader.ToDouble(tokens[1], "X"), reader.ToDouble(tokens[2], "Y"));
        view.corners.push_back(corner);
      }
      truth->views.push_back(std::move(view));
    }
  } catch (const ParseError& e) {
    *error = e.what();
    return false;
  }
  return true;
}

}  // namespace mvg::synth
