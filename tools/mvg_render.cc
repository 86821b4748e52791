// mvg-render: synthetic views with exact ground truth, rendered on the CPU.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "lib/calib/target.h"
#include "lib/io/colmap_model.h"
#include "lib/util/atomic_file.h"
#include "lib/util/progress.h"
#include "lib/util/text.h"
#include "lib/util/thread_pool.h"
#include "synth/dataset.h"
#include "synth/gltf_scene.h"
#include "synth/manifest.h"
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
  mvg-render --scene builtin --trajectory orbit --views 36 --elevation-deg 25 --image-size 1280x960 \
      --camera-model SIMPLE_RADIAL --camera-params 1000,640,480,-0.05 --seed 7 --out data/orbit
  mvg-render --scene builtin:chessboard --board chessboard:9x6:0.04 --views 40 --image-size 1280x960 \
      --camera-model OPENCV --camera-params 900,900,640,480,-0.2,0.05,0.001,-0.001 --out data/calib
  mvg-render --scene builtin:charuco --board charuco:12x9:0.03:0.021:DICT_5X5_250 --image-size 1280x960 \
      --camera-model OPENCV_FISHEYE --camera-params 600,600,640,480,0.03,-0.01,0.002,-0.0003 --out data/charuco
  mvg-render --scene builtin:charuco-cube --board charuco-cube:8x6:0.04:0.028 --image-size 1280x960 \
      --camera-model OPENCV --camera-params 1000,1000,640,480,-0.1,0.02,0,0 --out data/cube
  mvg-render --scene Duck.glb --trajectory random --views 20 --camera-model PINHOLE --out data/duck
  mvg-render --scene builtin --model sparse/0 --out data/replay

Exit status: 0 on success, 1 on bad input (missing file, bad scene, a view that sees
nothing), 2 on bad usage.)";

struct Args {
  std::string scene = "builtin";
  std::string trajectory;  // Default: orbit, random for the board scenes.
  int views = 20;
  std::string image_size = "640x480";
  std::string camera_model = "PINHOLE";
  std::string camera_params;  // Default: CameraFromFlags' (focal 0.9 * width, centred, no distortion).
  uint64_t seed = 0;
  std::string out;
  std::string model;  // Render the images of this COLMAP model instead of a trajectory.
  std::string board;  // Default: kDefaultBoards' for the scene.
  double elevation_deg = 20;
  double radius = 0;
  double street_distance = 0;  // --trajectory street; 0: an eighth of the scene's smaller side.
  int threads = 0;
  // The renderer's and the courtyard's own options, bound to their flags;
  // mvg-render anti-aliases by default (ViewRenderOptions: 1 sample).
  synth::DatasetOptions dataset = [] {
    synth::DatasetOptions options;
    options.render.supersample = 2;
    return options;
  }();
  synth::CourtyardOptions courtyard;
  double min_depth = -1;  // < 0: the scene's.
  double min_overlap = synth::PlacementOptions().min_overlap;
};

// The board a board scene draws without --board.
const std::map<std::string, std::string> kDefaultBoards = {
    {"builtin:chessboard", "chessboard:9x6:0.04"},
    {"builtin:charuco", "charuco:10x7:0.04:0.028:DICT_5X5_250"},
    {"builtin:charuco-cube", "charuco-cube:8x6:0.04:0.028:DICT_5X5_250"}};

// --board for a board scene (lib/calib's one parser), whose kind must be the scene's.
BoardSpec SceneBoard(const std::string& scene, const std::string& board_text) {
  const std::string text = board_text.empty() ? kDefaultBoards.at(scene) : board_text;
  std::string error;
  const std::optional<BoardSpec> board = ParseTargetSpec(text, &error);
  if (!board) throw ToolError("--board: " + error, "e.g. --board " + kDefaultBoards.at(scene));
  const std::string kind = text.substr(0, text.find(':'));
  if ("builtin:" + kind != scene) {
    throw ToolError("--board " + text + " is a " + kind + ", the scene " + scene + " draws a " + scene.substr(8),
                    "e.g. --board " + kDefaultBoards.at(scene));
  }
  return *board;
}

synth::Scene LoadScene(const Args& args) {
  synth::Scene scene;
  if (!args.board.empty() && kDefaultBoards.count(args.scene) == 0) {
    throw ToolError("--board belongs to the board scenes (builtin:chessboard, builtin:charuco, builtin:charuco-cube), "
                    "not " + args.scene);
  }
  if (args.scene == "builtin" || args.scene == "builtin:courtyard") {
    scene = synth::MakeCourtyardScene(args.seed, args.courtyard);
  } else if (args.scene == "builtin:facade") {
    scene = synth::MakeFacadeScene(args.seed, args.courtyard);
  } else if (args.scene == "builtin:chessboard") {
    const ChessboardSpec spec = SceneBoard(args.scene, args.board).chessboard;
    scene = synth::MakeChessboardScene(spec.cols, spec.rows, spec.square);
  } else if (args.scene == "builtin:charuco") {
    const CharucoSpec spec = SceneBoard(args.scene, args.board).charuco;
    scene = synth::MakeCharucoScene(spec.squares_x, spec.squares_y, spec.square, spec.marker, spec.dictionary,
                                    spec.dictionary_name);
  } else if (args.scene == "builtin:charuco-cube") {
    const CharucoSpec spec = SceneBoard(args.scene, args.board).charuco;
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

// The views of --model: its own cameras, poses and names ('/' in a name
// becomes '_').
std::vector<synth::ViewSpec> ViewsFromModel(const std::string& dir, std::map<camera_t, Camera>* cameras) {
  std::vector<synth::ViewSpec> views;
  Reconstruction model;
  std::string error;
  if (!ReadColmapModel(dir, &model, &error)) throw ToolError(error);
  if (model.images.empty()) throw ToolError("--model has no images: " + dir);
  // The model's own cameras and poses.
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
  // The renderer's limits, as for --image-size (a width of 2^32 + 1 was
  // rendered 1 pixel wide while the truth said 4294967297, #16).
  for (const auto& [camera_id, camera] : model.cameras) {
    if (camera.width < 8 || camera.height < 8 || camera.width > 8192 || camera.height > 8192) {
      throw ToolError("--model " + dir + ": camera " + std::to_string(camera_id) + " is " +
                      std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                      ", outside the renderer's 8x8 to 8192x8192");
    }
  }
  *cameras = model.cameras;
  return views;
}

// The views of a generated trajectory, placed clear of the geometry (board
// views by their corners, then checked for clearance), named 000001.png, ...
std::vector<synth::ViewSpec> GeneratedViews(const Args& args, const synth::Scene& scene, const std::string& trajectory,
                                            uint64_t width, uint64_t height, std::map<camera_t, Camera>* cameras) {
  std::vector<synth::ViewSpec> views;
  const Camera camera = CameraFromFlags(args.camera_model, args.camera_params, width, height);
  (*cameras)[camera.camera_id] = camera;
  std::vector<Rigid3d> poses;
  synth::PlacementOptions placement;
  placement.min_depth = args.min_depth;
  placement.min_overlap = args.min_overlap;
  const bool board_views = trajectory == "cover" || (trajectory == "random" && scene.target);
  if (!board_views) {
    synth::TrajectoryRequest request;
    request.type = trajectory;
    request.views = args.views;
    request.elevation_deg = args.elevation_deg;
    request.radius = args.radius;
    request.street_distance = args.street_distance;
    request.seed = args.seed;
    request.placement = placement;
    std::string error;
    const auto placed = synth::PlaceTrajectory(scene, camera, request, &error);
    if (!placed) throw ToolError(error);
    poses = *placed;
  } else if (trajectory == "cover") {
    if (!scene.target) throw ToolError("--trajectory cover needs a board scene (builtin:charuco)");
    if (scene.target->board.NumFaces() > 1) throw ToolError("--trajectory cover needs a single board (builtin:charuco), not " + scene.name);
    std::string error;
    const auto board_poses = synth::CoveringBoardTrajectory(scene, camera, args.views, args.seed,
                                                            std::min(100, scene.target->board.CornerCols() * scene.target->board.CornerRows() / 3),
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
  return views;
}

int Run(const Args& args) {
  uint64_t width = 0, height = 0;
  ParseImageSize(args.image_size, "--image-size", &width, &height);
  if (width < 8 || height < 8 || width > 8192 || height > 8192) {
    throw ToolError("--image-size must be between 8x8 and 8192x8192: " + args.image_size);
  }
  if (args.views < 1) throw ToolError("--views must be at least 1");
  if (args.out.empty()) throw ToolError("--out is required");
  if (IsFile(args.out)) throw ToolError("--out must be a folder: " + args.out);
  if (!args.model.empty()) RequireDir(args.model, "--model folder");

  // Fail fast, before building the scene.
  if (args.model.empty()) CameraFromFlags(args.camera_model, args.camera_params, width, height);
  synth::Scene scene = LoadScene(args);
  Log(2, "scene %s: %zu triangles, %zu vertices, %zu textures\n", scene.name.c_str(), scene.NumTriangles(),
      scene.NumVertices(), scene.textures.size());

  std::map<camera_t, Camera> cameras;
  std::vector<synth::ViewSpec> views;
  std::string trajectory = args.trajectory.empty() ? (scene.target ? "random" : "orbit") : args.trajectory;
  if (!args.model.empty()) {
    views = ViewsFromModel(args.model, &cameras);
    trajectory = "poses";
  } else {
    views = GeneratedViews(args, scene, trajectory, width, height, &cameras);
  }

  EnsureDir(args.out);
  synth::DatasetOptions options = args.dataset;
  options.render.threads = ResolveNumThreads(args.threads);
  options.raster_threads = options.render.threads;
  options.seed = args.seed;
  // No command line here: the truth must not depend on --threads or paths.
  options.comment = std::string("mvg-render ") + MVG_VERSION + " ground truth (how: see manifest.json)";
  Progress progress("rendered", views.size());
  options.progress = [&](size_t done, size_t) { progress.Update(done); };
  synth::DatasetSummary summary;
  std::string error;
  if (!synth::RenderDataset(scene, cameras, views, options, args.out, &summary, &error)) throw ToolError(error);
  progress.Finish();

  synth::ManifestRequest request;
  request.version = MVG_VERSION;
  request.command_line = CommandLine();
  request.seed = args.seed;
  request.scene_source = args.scene;
  request.trajectory = trajectory;
  request.elevation_deg = args.elevation_deg;
  request.orbit_radius = args.radius > 0 ? args.radius : scene.Hint().orbit_radius;
  request.poses_model = args.model;
  if (args.scene == "builtin" || args.scene == "builtin:courtyard") {
    request.triangle_budget = args.courtyard.target_triangles;
  }
  if (args.scene == "builtin" || args.scene == "builtin:courtyard" || args.scene == "builtin:facade") {
    request.texture_size = args.courtyard.texture_size;
  }
  const std::string manifest = synth::ManifestJson(request, scene, cameras, views, options, summary);
  if (!WriteFileAtomic(args.out + "/manifest.json", manifest, &error)) throw ToolError(error);

  const double n = static_cast<double>(views.size());
  Log(1, "wrote %s: %zu images %llux%llu, %zu points3D, %zu observations%s\n", args.out.c_str(), views.size(),
      static_cast<unsigned long long>(width), static_cast<unsigned long long>(height), summary.num_points3D, summary.num_observations,
      scene.target ? ", corners.txt" : "");
  Log(1, "time: render %.3f s (%.1f fps incl. readback), write %.3f s, truth %.3f s\n", summary.render_s,
      n / std::max(summary.render_s, 1e-9), summary.write_s, summary.truth_s);
  return 0;
}

int Main(int argc, char** argv) {
  SetCommandLine(argc, argv);
  CLI::App app(kDescription, "mvg-render");
  SetUpApp(app, "mvg-render", kFooter);
  Args args;
  bool quiet = false, verbose = false;
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // The last of a repeated option wins.
  AddVerbosityFlags(app, &quiet, &verbose, "Print more on stderr");
  app.add_option("--scene", args.scene,
                 "builtin, builtin:courtyard, builtin:facade, builtin:chessboard, builtin:charuco, builtin:charuco-cube, "
                 "FILE.gltf or FILE.glb");
  app.add_option("--trajectory", args.trajectory,
                 "orbit (around the scene centre), forward (a walk through), random (look-at views in a shell; "
                 "for the chessboard: random views that keep the board in view), street (a loop along the walls, "
                 "each view looking at the wall beside it, so that it overlaps only its neighbours), cover (board scenes: partly visible "
                 "boards anchored at the image corners, edge midpoints and anywhere, so that the views cover the "
                 "whole image; for ChArUco) (default: orbit; random for the board scenes)")
      ->check(CLI::IsMember({"orbit", "forward", "random", "street", "cover"}));
  app.add_option("--views", args.views, "Number of views")->check(Within(1, 1000000));
  app.add_option("--image-size,--size", args.image_size, "Image size WxH, 8x8 to 8192x8192 (--size: an alias)");
  app.add_option("--camera-model", args.camera_model, "COLMAP camera model: " + AllCameraModelNames());
  app.add_option("--camera-params", args.camera_params,
                 "That model's params, comma-separated, in COLMAP's order (default: focal length 0.9 * width, "
                 "principal point at the centre, no distortion)");
  app.add_option("--seed", args.seed, "Seed of the procedural textures, random poses, gt sampling and noise");
  app.add_option("--out", args.out, "Output folder (created if missing)")->required();
  app.add_option("--model", args.model,
                 "Render the images of this COLMAP model folder (its poses, cameras and names) instead of a "
                 "trajectory; --camera-model, --camera-params and --image-size are then unused");
  app.add_option("--board", args.board,
                 "The target of a board scene, KIND:COLSxROWS:SQUARE[:MARKER[:DICT]] as mvg-calibrate --board, KIND "
                 "the scene's: chessboard:COLSxROWS:SQUARE (inner corners; default " +
                     kDefaultBoards.at("builtin:chessboard") +
                     "), charuco:COLSxROWS:SQUARE:MARKER[:DICT] (squares, as cv::aruco::CharucoBoard::create; default " +
                     kDefaultBoards.at("builtin:charuco") + "), charuco-cube:... (each face; default " +
                     kDefaultBoards.at("builtin:charuco-cube") + "); sides in metres");
  app.add_option("--elevation-deg", args.elevation_deg, "Orbit elevation above the horizontal in degrees")
      ->check(Within(-89, 89));
  app.add_option("--radius", args.radius, "Orbit radius in metres, 0 = the scene's")->check(Within(0, 1e6));
  app.add_option("--street-distance", args.street_distance,
                 "Street loop's distance from the walls in metres, 0 = an eighth of the scene's smaller side")
      ->check(Within(0, 1e6));
  app.add_option("--supersample", args.dataset.render.supersample,
                 "Anti-aliasing: samples per pixel along each axis")
      ->check(Within(1, 8));
  app.add_option("--noise-grey-levels", args.dataset.noise_sigma,
                 "Sigma of the Gaussian noise added to the images, in 8-bit grey levels")
      ->check(Within(0.0, 100.0));
  app.add_option("--blur-px", args.dataset.blur_sigma_px, "Sigma of the Gaussian blur in pixels")
      ->check(Within(0.0, 50.0));
  app.add_flag("--lighting", args.dataset.render.settings.lighting, "Simple headlight shading instead of unlit base colour");
  app.add_option("--points-per-view", args.dataset.tracks.points_per_view, "Surface points drawn per view for gt/")
      ->check(Within(0, 1000000));
  app.add_option("--visibility-tolerance", args.dataset.tracks.visibility_tolerance,
                 "Relative depth agreement for an observation to count as visible")
      ->check(Within(1e-6, 0.5));
  app.add_option("--triangles", args.courtyard.target_triangles, "Triangle budget of the builtin courtyard")
      ->check(Within(1000, 5000000));
  app.add_option("--texture-size", args.courtyard.texture_size,
                 "Side in texels of the builtin courtyard's ground texture; walls and objects scale with it")
      ->check(Within(64, 8192));
  app.add_option("--max-half-fov-deg", args.dataset.render.max_half_fov_deg,
                 "Widest ray rendered for distorted cameras, degrees off-axis per image axis")
      ->check(Within(10.0, 85.0));
  app.add_option("--min-depth", args.min_depth,
                 "Generated views keep at least 90% of the image farther than this (camera z, metres); views that "
                 "do not are moved or drawn again, else an error (-1: the scene's: courtyard and facade 2.5, "
                 "boards 2 squares, files 0.3 x half the bounds' diagonal)")
      ->check(Within(-1, 1e6));
  app.add_option("--min-overlap", args.min_overlap,
                 "Orbit and forward views overlap their predecessor, random views some earlier view, by at least "
                 "this fraction of the image's surface (both ways; 0: not checked)")
      ->check(Within(0.0, 1.0));
  AddThreadsOption(app, &args.threads, "rasterization and resampling");
  return ParseAndRun(app, argc, argv, quiet, verbose, [&] { return Run(args); });
}

}  // namespace
}  // namespace mvg

int main(int argc, char** argv) { return mvg::Main(argc, argv); }
