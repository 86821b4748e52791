// mvg-render: synthetic views with exact ground truth, rendered on the CPU.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <regex>

#include "lib/calib/target.h"
#include "lib/io/colmap_model.h"
#include "lib/util/atomic_file.h"
#include "lib/util/progress.h"
#include "lib/util/text.h"
#include "synth/dataset.h"
#include "synth/gltf_scene.h"
#include "synth/procedural.h"
#include "synth/trajectory.h"
#include "tools/cli.h"
#include "tools/tool_common.h"

namespace mvg {
namespace {

constexpr const char* kDescription =
    "Render synthetic views of a scene on the CPU (OSMesa/llvmpipe, no GPU) and write, beside "
    "the PNG images, their exact truth: a COLMAP text model in gt/ (true cameras, "
    "cam_from_world of every view, points3D sampled on the visible surfaces with tracks at "
    "their exact sub-pixel projections), per-view float32 depth maps in depth/, corner truth "
    "for calibration targets (corners.txt), and manifest.json with everything needed to "
    "reproduce. Distorted camera models are rendered through a supersampled virtual pinhole "
    "and resampled through the model, so the images carry the distortion exactly. See "
    "docs/render.md for the file formats.";

constexpr const char* kFooter = R"(Scenes:
  builtin, builtin:courtyard  walled courtyard with boxes and spheres, ~100k triangles,
                              high-contrast procedural textures from --seed (default)
  builtin:facade              repetition on purpose: the courtyard's ground and walls, no objects,
                              80 identical windows (one texture) on the walls; for matcher and
                              mapper robustness
  builtin:chessboard          planar chessboard (--board), random views that keep it in view
  builtin:charuco             OpenCV 4.6 ChArUco board (--board), random views that keep it in view;
                              corners.txt carries the ChArUco corner ids
  builtin:charuco-cube        three such boards (--board, each face) on the inside of a cube's
                              corner, marker ids disjoint; a non-planar target (DLT calibration)
  FILE.gltf, FILE.glb         glTF 2.0 (meshes, node transforms, base-colour textures)

Examples:
  mvg-render --out data/courtyard
  mvg-render --scene builtin --trajectory orbit --views 36 --elevation 25 --size 1280x960 \
      --camera SIMPLE_RADIAL:1000,640,480,-0.05 --seed 7 --out data/orbit
  mvg-render --scene builtin:chessboard --board 9x6:0.04 --views 40 --size 1280x960 \
      --camera OPENCV:900,900,640,480,-0.2,0.05,0.001,-0.001 --out data/calib
  mvg-render --scene builtin:charuco --board 12x9:0.03:0.021:DICT_5X5_250 --size 1280x960 \
      --camera OPENCV_FISHEYE:600,600,640,480,0.03,-0.01,0.002,-0.0003 --out data/charuco
  mvg-render --scene builtin:charuco-cube --board 8x6:0.04:0.028 --size 1280x960 \
      --camera OPENCV:1000,1000,640,480,-0.1,0.02,0,0 --out data/cube
  mvg-render --scene Duck.glb --trajectory random --views 20 --camera PINHOLE --out data/duck
  mvg-render --scene builtin --poses sparse/0 --out data/replay

Exit status: 0 on success, 1 on bad input (missing file, bad scene, a view that sees
nothing), 2 on bad usage.)";

struct Args {
  std::string scene = "builtin";
  std::string trajectory;  // Default: orbit, random for the chessboard.
  int views = 20;
  std::string size = "640x480";
  std::string camera = "PINHOLE";
  uint64_t seed = 0;
  std::string out;
  std::string poses;
  std::string board;  // Default: 9x6:0.04 (chessboard), 10x7:0.04:0.028 (ChArUco).
  double elevation_deg = 20;
  double radius = 0;
  int supersample = 2;
  double noise = 0;
  double blur = 0;
  bool lighting = false;
  int points_per_view = 500;
  double visibility_tolerance = 0.005;
  int threads = 2;
  int triangles = 100000;
  int texture_size = 2048;
  double max_half_fov_deg = 80;
  double min_depth = -1;  // < 0: the scene's.
  double min_overlap = synth::PlacementOptions().min_overlap;
};

void ParseSize(const std::string& text, int* width, int* height) {
  static const std::regex pattern(R"((\d+)x(\d+))");
  std::smatch m;
  if (!std::regex_match(text, m, pattern)) throw ToolError("--size must be WxH, e.g. 640x480: " + text);
  *width = std::stoi(m[1]);
  *height = std::stoi(m[2]);
  if (*width < 8 || *height < 8 || *width > 8192 || *height > 8192) {
    throw ToolError("--size must be between 8x8 and 8192x8192: " + text);
  }
}

Camera ParseCamera(const std::string& text, int width, int height) {
  const size_t colon = text.find(':');
  const std::string name = text.substr(0, colon);
  const std::optional<CameraModelId> model = CameraModelIdFromName(name);
  if (!model) {
    throw ToolError("unknown camera model '" + name + "'", "use one of " + AllCameraModelNames());
  }
  // Default: focal length 0.9 * width (58 degrees horizontal field of view),
  // principal point at the centre, no distortion.
  Camera camera = Camera::CreateDefault(1, *model, 0.9 * width, width, height);
  if (colon != std::string::npos) {
    std::vector<double> params;
    std::stringstream stream(text.substr(colon + 1));
    std::string token;
    while (std::getline(stream, token, ',')) {
      char* end = nullptr;
      const double value = std::strtod(token.c_str(), &end);
      if (token.empty() || *end != '\0' || !std::isfinite(value)) {
        throw ToolError("--camera: bad parameter '" + token + "' in " + text);
      }
      params.push_back(value);
    }
    const int expected = NumParamsOfModel(*model);
    if (static_cast<int>(params.size()) != expected) {
      throw ToolError("--camera: " + name + " takes " + std::to_string(expected) + " parameters (" +
                      ParamsInfoOfModel(*model) + "), got " + std::to_string(params.size()));
    }
    camera.params = params;
  }
  const std::string problem = camera.Validate();
  if (!problem.empty()) throw ToolError("--camera " + text + ": " + problem);
  return camera;
}

synth::Scene LoadScene(const Args& args) {
  synth::Scene scene;
  if (args.scene == "builtin" || args.scene == "builtin:courtyard") {
    synth::CourtyardOptions options;
    options.target_triangles = args.triangles;
    options.texture_size = args.texture_size;
    scene = synth::MakeCourtyardScene(args.seed, options);
  } else if (args.scene == "builtin:facade") {
    synth::CourtyardOptions options;
    options.texture_size = args.texture_size;
    scene = synth::MakeFacadeScene(args.seed, options);
  } else if (args.scene == "builtin:chessboard") {
    static const std::regex pattern(R"((\d+)x(\d+):([0-9.eE+-]+))");
    std::smatch m;
    const std::string board = args.board.empty() ? "9x6:0.04" : args.board;
    if (!std::regex_match(board, m, pattern)) {
      throw ToolError("--board must be COLSxROWS:SQUARE (inner corners, square side in metres): " + args.board);
    }
    const int cols = std::stoi(m[1]), rows = std::stoi(m[2]);
    const double square = std::stod(m[3]);
    if (cols < 2 || rows < 2 || !(square > 0)) throw ToolError("--board needs at least 2x2 inner corners and a positive square: " + args.board);
    scene = synth::MakeChessboardScene(cols, rows, square);
  } else if (args.scene == "builtin:charuco") {
    std::string error;
    const auto board = ParseTargetSpec("charuco:" + (args.board.empty() ? std::string("10x7:0.04:0.028") : args.board),
                                       &error);
    if (!board) throw ToolError("--board for builtin:charuco: " + error, "e.g. --board 12x9:0.03:0.021:DICT_5X5_250");
    const CharucoSpec& spec = board->charuco;
    scene = synth::MakeCharucoScene(spec.squares_x, spec.squares_y, spec.square, spec.marker, spec.dictionary,
                                    spec.dictionary_name);
  } else if (args.scene == "builtin:charuco-cube") {
    std::string error;
    const auto board = ParseTargetSpec(
        "charuco-cube:" + (args.board.empty() ? std::string("8x6:0.04:0.028") : args.board), &error);
    if (!board) throw ToolError("--board for builtin:charuco-cube: " + error, "e.g. --board 8x6:0.04:0.028:DICT_5X5_250");
    const CharucoSpec& spec = board->charuco;
    scene = synth::MakeCharucoCubeScene(spec.squares_x, spec.squares_y, spec.square, spec.marker, spec.dictionary,
                                        spec.dictionary_name);
  } else if (args.scene.rfind("builtin:", 0) == 0) {
    throw ToolError("unknown builtin scene '" + args.scene + "'",
                    "use builtin, builtin:courtyard, builtin:facade, builtin:chessboard, builtin:charuco or builtin:charuco-cube");
  } else {
    RequireFile(args.scene, "scene file");
    std::string error;
    if (!synth::LoadGltfScene(args.scene, &scene, &error)) throw ToolError(error);
  }
  const std::string problem = scene.Validate();
  if (!problem.empty()) throw ToolError(args.scene + ": " + problem);
  return scene;
}

nlohmann::json PoseJson(const Rigid3d& b_from_a) {
  const Eigen::Quaterniond& q = b_from_a.rotation;
  return {{"qw", q.w()}, {"qx", q.x()}, {"qy", q.y()}, {"qz", q.z()},
          {"tx", b_from_a.translation.x()}, {"ty", b_from_a.translation.y()}, {"tz", b_from_a.translation.z()}};
}

int Run(const Args& args) {
  int width = 0, height = 0;
  ParseSize(args.size, &width, &height);
  if (args.views < 1) throw ToolError("--views must be at least 1");
  if (args.out.empty()) throw ToolError("--out is required");
  if (IsFile(args.out)) throw ToolError("--out must be a folder: " + args.out);
  if (!args.poses.empty()) RequireDir(args.poses, "--poses model");

  if (args.poses.empty()) ParseCamera(args.camera, width, height);  // Fail fast, before building the scene.
  synth::Scene scene = LoadScene(args);
  Log(2, "scene %s: %zu triangles, %zu vertices, %zu textures\n", scene.name.c_str(), scene.NumTriangles(),
      scene.NumVertices(), scene.textures.size());

  std::map<camera_t, Camera> cameras;
  std::vector<synth::ViewSpec> views;
  std::string trajectory = args.trajectory.empty() ? (scene.chessboard ? "random" : "orbit") : args.trajectory;
  if (!args.poses.empty()) {
    Reconstruction model;
    std::string error;
    if (!ReadColmapModel(args.poses, &model, &error)) throw ToolError(error);
    if (model.images.empty()) throw ToolError("--poses model has no images: " + args.poses);
    trajectory = "poses";
    // The model's own cameras unless --camera or --size was given explicitly.
    for (const auto& [image_id, image] : model.images) {
      synth::ViewSpec spec;
      spec.name = image.name;
      spec.camera_id = image.camera_id;
      spec.cam_from_world = image.cam_from_world;
      if (spec.name.find('/') != std::string::npos) {
        for (char& c : spec.name) if (c == '/') c = '_';
      }
      views.push_back(spec);
    }
    cameras = model.cameras;
  } else {
    const Camera camera = ParseCamera(args.camera, width, height);
    cameras[camera.camera_id] = camera;
    std::vector<Rigid3d> poses;
    synth::PlacementOptions placement;
    placement.min_depth = args.min_depth;
    placement.min_overlap = args.min_overlap;
    const bool board_views = trajectory == "cover" || (trajectory == "random" && scene.chessboard);
    if (!board_views) {
      synth::TrajectoryRequest request;
      request.type = trajectory;
      request.views = args.views;
      request.elevation_deg = args.elevation_deg;
      request.radius = args.radius;
      request.seed = args.seed;
      request.placement = placement;
      std::string error;
      const auto placed = synth::PlaceTrajectory(scene, camera, request, &error);
      if (!placed) throw ToolError(error);
      poses = *placed;
    } else if (trajectory == "cover") {
      if (!scene.chessboard) throw ToolError("--trajectory cover needs a board scene (builtin:charuco)");
      if (scene.chessboard->NumFaces() > 1) throw ToolError("--trajectory cover needs a single board (builtin:charuco), not " + scene.name);
      std::string error;
      const auto board_poses = synth::CoveringBoardTrajectory(scene, camera, args.views, args.seed,
                                                              std::min(100, scene.chessboard->cols * scene.chessboard->rows / 3),
                                                              &error);
      if (!board_poses) throw ToolError(error, "use a larger board");
      poses = *board_poses;
    } else {
      std::string error;
      const auto board_poses = synth::ChessboardTrajectory(scene, camera, args.views, args.seed, &error);
      if (!board_poses) throw ToolError(error, "use a smaller board, a shorter focal length or less distortion");
      poses = *board_poses;
    }
    if (board_views) {
      // Board views are placed by their corners; they must be clear all the same.
      std::string error;
      if (!synth::CheckViewsClear(synth::ViewChecker(scene, camera, placement), poses, &error)) {
        throw ToolError("--trajectory " + trajectory + ": " + error, "use a smaller --min-depth");
      }
    }
    for (size_t k = 0; k < poses.size(); ++k) {
      synth::ViewSpec spec;
      char name[32];
      std::snprintf(name, sizeof(name), "%06zu.png", k + 1);
      spec.name = name;
      spec.camera_id = camera.camera_id;
      spec.cam_from_world = poses[k];
      views.push_back(spec);
    }
  }

  EnsureDir(args.out);
  synth::DatasetOptions options;
  options.render.supersample = args.supersample;
  options.render.threads = args.threads;
  options.render.max_half_fov_deg = args.max_half_fov_deg;
  options.render.settings.lighting = args.lighting;
  options.raster_threads = args.threads;
  options.blur_sigma_px = args.blur;
  options.noise_sigma = args.noise;
  options.seed = args.seed;
  options.tracks.points_per_view = args.points_per_view;
  options.tracks.visibility_tolerance = args.visibility_tolerance;
  // No command line here: the truth must not depend on --threads or paths.
  options.comment = std::string("mvg-render ") + MVG_VERSION + " ground truth (how: see manifest.json)";
  Progress progress("rendered", views.size());
  options.progress = [&](size_t done, size_t) { progress.Update(done); };
  synth::DatasetSummary summary;
  std::string error;
  if (!synth::RenderDataset(scene, cameras, views, options, args.out, &summary, &error)) throw ToolError(error);
  progress.Finish();

  nlohmann::json manifest;
  manifest["tool"] = "mvg-render";
  manifest["version"] = MVG_VERSION;
  manifest["command_line"] = CommandLine();
  manifest["seed"] = args.seed;
  const Eigen::AlignedBox3d bounds = scene.Bounds();
  manifest["scene"] = {{"source", args.scene}, {"name", scene.name}, {"triangles", scene.NumTriangles()},
                       {"vertices", scene.NumVertices()}, {"textures", scene.textures.size()},
                       {"bounds_min", {bounds.min().x(), bounds.min().y(), bounds.min().z()}},
                       {"bounds_max", {bounds.max().x(), bounds.max().y(), bounds.max().z()}},
                       {"up_in_world", {scene.up_in_world.x(), scene.up_in_world.y(), scene.up_in_world.z()}}};
  if (args.scene == "builtin" || args.scene == "builtin:courtyard") {
    manifest["scene"]["triangle_budget"] = args.triangles;
  }
  if (args.scene == "builtin" || args.scene == "builtin:courtyard" || args.scene == "builtin:facade") {
    manifest["scene"]["texture_size"] = args.texture_size;
  }
  if (!scene.repetition.empty()) manifest["scene"]["repetition"] = scene.repetition;
  if (scene.chessboard) {
    manifest["scene"]["board"] = {{"cols", scene.chessboard->cols}, {"rows", scene.chessboard->rows},
                                  {"square", scene.chessboard->square},
                                  {"target_from_world", PoseJson(scene.chessboard->target_from_world)}};
    if (scene.chessboard->IsCharuco()) {
      manifest["scene"]["board"]["squares_x"] = scene.chessboard->cols + 1;
      manifest["scene"]["board"]["squares_y"] = scene.chessboard->rows + 1;
      manifest["scene"]["board"]["marker"] = scene.chessboard->marker;
      manifest["scene"]["board"]["dictionary"] = scene.chessboard->dictionary;
    }
    if (!scene.chessboard->target_from_faces.empty()) {
      nlohmann::json faces = nlohmann::json::array();
      for (const Rigid3d& target_from_face : scene.chessboard->target_from_faces) faces.push_back(PoseJson(target_from_face));
      manifest["scene"]["board"]["target_from_faces"] = faces;
    }
  }
  manifest["trajectory"] = {{"type", trajectory}, {"views", views.size()}};
  if (trajectory == "orbit") {
    manifest["trajectory"]["elevation_deg"] = args.elevation_deg;
    manifest["trajectory"]["radius"] = args.radius > 0 ? args.radius : scene.Hint().orbit_radius;
  }
  if (!args.poses.empty()) manifest["trajectory"]["poses"] = args.poses;
  nlohmann::json camera_list = nlohmann::json::array();
  for (const auto& [id, camera] : cameras) {
    const synth::PinholeView& v = summary.virtual_views.at(id);
    camera_list.push_back({{"camera_id", id}, {"model", camera.ModelName()}, {"width", camera.width},
                           {"height", camera.height}, {"params", camera.params},
                           {"virtual_pinhole", {{"width", v.width}, {"height", v.height}, {"fx", v.fx},
                                                {"fy", v.fy}, {"cx", v.cx}, {"cy", v.cy}}}});
  }
  manifest["cameras"] = camera_list;
  manifest["render"] = {{"supersample", args.supersample}, {"lighting", args.lighting},
                        {"noise_sigma", args.noise}, {"blur_sigma_px", args.blur},
                        {"max_half_fov_deg", args.max_half_fov_deg}, {"renderer", summary.renderer},
                        {"pixel_convention", "COLMAP: top-left image corner (0,0), first pixel centre (0.5,0.5)"}};
  manifest["ground_truth"] = {{"points_per_view", args.points_per_view},
                              {"visibility_tolerance", args.visibility_tolerance},
                              {"min_track_length", 2},
                              {"points3D", summary.num_points3D},
                              {"observations", summary.num_observations}};
  nlohmann::json images = nlohmann::json::array();
  for (size_t k = 0; k < views.size(); ++k) {
    images.push_back({{"image_id", k + 1}, {"name", views[k].name}, {"camera_id", views[k].camera_id},
                      {"image", "images/" + views[k].name}, {"depth", "depth/" + views[k].name + ".depth"},
                      {"cam_from_world", PoseJson(views[k].cam_from_world)}});
  }
  manifest["images"] = images;
  manifest["files"] = {{"images", "images/"}, {"depth", "depth/"}, {"gt", "gt/"}};
  if (scene.chessboard) manifest["files"]["corners"] = "corners.txt";
  if (!WriteFileAtomic(args.out + "/manifest.json", manifest.dump(2) + "\n", &error)) throw ToolError(error);

  const double n = static_cast<double>(views.size());
  Log(1, "wrote %s: %zu images %dx%d, %zu points3D, %zu observations%s\n", args.out.c_str(), views.size(),
      width, height, summary.num_points3D, summary.num_observations,
      scene.chessboard ? ", corners.txt" : "");
  Log(1, "time: render %.3f s (%.1f fps incl. readback), write %.3f s, truth %.3f s\n", summary.render_s,
      n / std::max(summary.render_s, 1e-9), summary.write_s, summary.truth_s);
  return 0;
}

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-render");
  app.footer(kFooter);
  app.set_version_flag("--version", std::string("mvg-render ") + MVG_VERSION);
  Args args;
  bool quiet = false, verbose = false;
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // The last of a repeated option wins.
  app.add_flag("-q,--quiet", quiet, "Print nothing but errors on stderr");
  app.add_flag("-v,--verbose", verbose, "Print more on stderr");
  app.add_option("--scene", args.scene,
                 "builtin, builtin:courtyard, builtin:facade, builtin:chessboard, builtin:charuco, builtin:charuco-cube, FILE.gltf or "
                 "FILE.glb (default: builtin)");
  app.add_option("--trajectory", args.trajectory,
                 "orbit (around the scene centre), forward (a walk through), random (look-at views in a shell; "
                 "for the chessboard: random views that keep the board in view), cover (board scenes: partly visible "
                 "boards anchored at the image corners, edge midpoints and anywhere, so that the views cover the "
                 "whole image; for ChArUco) (default: orbit; random for the board scenes)")
      ->check(CLI::IsMember({"orbit", "forward", "random", "cover"}));
  app.add_option("--views", args.views, "Number of views (default: 20)");
  app.add_option("--size", args.size, "Image size WxH (default: 640x480)");
  app.add_option("--camera", args.camera,
                 "MODEL[:p1,p2,...] with COLMAP's model names and parameter order; without parameters: "
                 "focal 0.9 * width, centred principal point, no distortion (default: PINHOLE)");
  app.add_option("--seed", args.seed, "Seed of the procedural textures, random poses, gt sampling and noise (default: 0)");
  app.add_option("--out", args.out, "Output folder (created if missing)")->required();
  app.add_option("--poses", args.poses, "Render the images of this COLMAP model (its poses and cameras) instead of a trajectory");
  app.add_option("--board", args.board,
                 "builtin:chessboard: COLSxROWS:SQUARE, inner corners and square side in metres (default: 9x6:0.04); "
                 "builtin:charuco: COLSxROWS:SQUARE:MARKER[:DICT], SQUARES (as cv::aruco::CharucoBoard::create), "
                 "sides in metres, DICT an OpenCV dictionary (default: 10x7:0.04:0.028:DICT_5X5_250); "
                 "builtin:charuco-cube: the same for each face (default: 8x6:0.04:0.028:DICT_5X5_250)");
  app.add_option("--elevation", args.elevation_deg, "Orbit elevation above the horizontal in degrees (default: 20)");
  app.add_option("--radius", args.radius, "Orbit radius in metres (default: the scene's)");
  app.add_option("--supersample", args.supersample, "Anti-aliasing: samples per pixel along each axis, 1-8 (default: 2)")
      ->check(CLI::Range(1, 8));
  app.add_option("--noise", args.noise, "Gaussian pixel noise sigma in grey levels (default: 0)")->check(CLI::Range(0.0, 100.0));
  app.add_option("--blur", args.blur, "Gaussian blur sigma in pixels (default: 0)")->check(CLI::Range(0.0, 50.0));
  app.add_flag("--lighting", args.lighting, "Simple headlight shading instead of unlit base colour");
  app.add_option("--points-per-view", args.points_per_view, "Surface points drawn per view for gt/ (default: 500)")
      ->check(CLI::Range(0, 1000000));
  app.add_option("--visibility-tolerance", args.visibility_tolerance,
                 "Relative depth agreement for an observation to count as visible (default: 0.005)")
      ->check(CLI::Range(1e-6, 0.5));
  app.add_option("--triangles", args.triangles, "Triangle budget of the builtin courtyard (default: 100000)")
      ->check(CLI::Range(1000, 5000000));
  app.add_option("--texture-size", args.texture_size,
                 "Side in texels of the builtin courtyard's ground texture; walls and objects scale with it (default: 2048)")
      ->check(CLI::Range(64, 8192));
  app.add_option("--max-half-fov", args.max_half_fov_deg,
                 "Widest ray rendered for distorted cameras, degrees off-axis per image axis (default: 80)")
      ->check(CLI::Range(10.0, 85.0));
  app.add_option("--min-depth", args.min_depth,
                 "Generated views keep at least 90% of the image farther than this (camera z, metres); views that "
                 "do not are moved or drawn again, else an error (default: the scene's: courtyard and facade 2.5, "
                 "boards 2 squares, files 0.3 x half the bounds' diagonal)");
  app.add_option("--min-overlap", args.min_overlap,
                 "Orbit and forward views overlap their predecessor, random views some earlier view, by at least "
                 "this fraction of the image's surface (both ways; 0: not checked) (default: 0.3)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--threads", args.threads, "Threads for rasterization and resampling (default: 2)")->check(CLI::Range(1, 256));
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] { return Run(args); });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
