#include "synth/procedural.h"

#include "lib/calib/target.h"  // CharucoCubeTargetFromFace (inline; synth does not link lib/calib).

#include <algorithm>
#include <cmath>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>

namespace mvg::synth {

uint64_t SceneRng::Next() {
  // splitmix64 (Steele, Lea, Flood, "Fast splittable pseudorandom number
  // generators", OOPSLA 2014).
  uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

double SceneRng::Uniform(double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(Next() >> 11) * 0x1.0p-53;
}

int SceneRng::UniformInt(int lo, int hi) {
  return lo + static_cast<int>(Next() % static_cast<uint64_t>(hi - lo + 1));
}

namespace {

// Courtyard views keep 90% of the image farther than this (metres).
constexpr double kCourtyardMinDepth = 2.5;

cv::Scalar RandomColor(SceneRng& rng) {
  // Mostly saturated, far-apart colours: high contrast in every channel.
  cv::Scalar color;
  for (int c = 0; c < 3; ++c) {
    color[c] = rng.Uniform() < 0.6 ? (rng.Uniform() < 0.5 ? rng.Uniform(0, 40) : rng.Uniform(215, 255))
                                    : rng.Uniform(0, 255);
  }
  return color;
}

// Multi-octave colour value noise plus random shapes at all scales.
Texture MakeRichTexture(SceneRng& rng, int width, int height, const std::string& name) {
  cv::Mat accum(height, width, CV_32FC3, cv::Scalar(0, 0, 0));
  double weight = 1;
  for (int cells = 3; cells <= std::max(width, height) / 8; cells *= 2) {
    const int gw = std::max(2, cells * width / std::max(width, height));
    const int gh = std::max(2, cells * height / std::max(width, height));
    cv::Mat grid(gh, gw, CV_32FC3);
    for (int y = 0; y < gh; ++y) {
      for (int x = 0; x < gw; ++x) {
        const float c2 = rng.Uniform(-1, 1), c1 = rng.Uniform(-1, 1), c0 = rng.Uniform(-1, 1);
        grid.at<cv::Vec3f>(y, x) = cv::Vec3f(c0, c1, c2);
      }
    }
    cv::Mat up;
    cv::resize(grid, up, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
    accum += up * weight;
    weight *= 0.7;
  }
  cv::Mat image;
  accum.convertTo(image, CV_8UC3, 70, 128);
  const double area = static_cast<double>(width) * height;
  const int num_shapes = static_cast<int>(area / 350);
  const double max_size = 0.04 * std::min(width, height);
  for (int s = 0; s < num_shapes; ++s) {
    // Log-uniform sizes: small shapes are many, big ones few.
    const double size = std::exp(rng.Uniform(std::log(2.0), std::log(max_size)));
    const int center_y = rng.UniformInt(0, height - 1), center_x = rng.UniformInt(0, width - 1);
    const cv::Point center(center_x, center_y);
    const cv::Scalar color = RandomColor(rng);
    const int kind = rng.UniformInt(0, 4);
    if (kind == 0) {
      cv::circle(image, center, std::max(1, static_cast<int>(size)), color, cv::FILLED, cv::LINE_AA);
    } else if (kind == 1) {
      const double angle = rng.Uniform(0, 2 * M_PI);
      const cv::Point end(center.x + static_cast<int>(2 * size * std::cos(angle)),
                          center.y + static_cast<int>(2 * size * std::sin(angle)));
      cv::line(image, center, end, color, std::max(1, static_cast<int>(size / 4)), cv::LINE_AA);
    } else if (kind == 2) {
      const double angle_deg = rng.Uniform(0, 180), aspect = rng.Uniform(0.2, 1);
      cv::ellipse(image, center, cv::Size(std::max(1, int(size)), std::max(1, int(size * aspect))), angle_deg, 0, 360,
                  color, cv::FILLED, cv::LINE_AA);
    } else if (kind == 3) {
      std::vector<cv::Point> polygon;
      const int n = rng.UniformInt(3, 6);
      for (int k = 0; k < n; ++k) {
        const double a = 2 * M_PI * (k + rng.Uniform(0, 0.8)) / n;
        const double r = size * rng.Uniform(0.4, 1.2);
        polygon.emplace_back(center.x + static_cast<int>(r * std::cos(a)),
                             center.y + static_cast<int>(r * std::sin(a)));
      }
      cv::fillPoly(image, std::vector<std::vector<cv::Point>>{polygon}, color, cv::LINE_AA);
    } else {
      cv::circle(image, center, std::max(2, static_cast<int>(size)), color,
                 std::max(1, static_cast<int>(size / 5)), cv::LINE_AA);
    }
  }
  // Fine grain over everything, shapes included (period ~3 texels): no two
  // small neighbourhoods look alike, so that a tiny blob's descriptor is not
  // that of every other tiny blob of the same kind.
  {
    const int gw = std::max(2, width / 3), gh = std::max(2, height / 3);
    cv::Mat grid(gh, gw, CV_32FC3);
    for (int y = 0; y < gh; ++y) {
      for (int x = 0; x < gw; ++x) {
        const float c2 = rng.Uniform(-1, 1), c1 = rng.Uniform(-1, 1), c0 = rng.Uniform(-1, 1);
        grid.at<cv::Vec3f>(y, x) = cv::Vec3f(c0, c1, c2);
      }
    }
    cv::Mat up, grain;
    cv::resize(grid, up, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
    image.convertTo(grain, CV_32FC3);
    grain += up * 24;
    grain.convertTo(image, CV_8UC3);
  }
  Texture texture;
  texture.width = width;
  texture.height = height;
  texture.name = name;
  texture.rgba.resize(static_cast<size_t>(width) * height * 4);
  for (int y = 0; y < height; ++y) {
    const cv::Vec3b* row = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < width; ++x) {
      uint8_t* p = &texture.rgba[(static_cast<size_t>(y) * width + x) * 4];
      p[0] = row[x][0];
      p[1] = row[x][1];
      p[2] = row[x][2];
      p[3] = 255;
    }
  }
  texture.sampler.wrap_s = texture.sampler.wrap_t = Sampler::kClampToEdge;
  return texture;
}

// A quad origin + s * axis_u + t * axis_v, s, t in [0, 1], split into
// nu x nv cells, texture coordinates (s, t) over the whole texture.
void AddGridQuad(Mesh* mesh, const Eigen::Vector3d& origin, const Eigen::Vector3d& axis_u,
                 const Eigen::Vector3d& axis_v, int nu, int nv) {
  const uint32_t base = static_cast<uint32_t>(mesh->positions_in_world.size());
  for (int j = 0; j <= nv; ++j) {
    for (int i = 0; i <= nu; ++i) {
      const double s = static_cast<double>(i) / nu, t = static_cast<double>(j) / nv;
      mesh->positions_in_world.push_back((origin + s * axis_u + t * axis_v).cast<float>());
      mesh->uvs.emplace_back(static_cast<float>(s), static_cast<float>(t));
    }
  }
  for (int j = 0; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      const uint32_t a = base + j * (nu + 1) + i, b = a + 1, c = a + nu + 1, d = c + 1;
      mesh->indices.insert(mesh->indices.end(), {a, b, d, a, d, c});
    }
  }
}

int AddTexturedMaterial(Scene* scene, Texture texture) {
  scene->textures.push_back(std::move(texture));
  Material material;
  material.texture = static_cast<int>(scene->textures.size()) - 1;
  scene->materials.push_back(material);
  return static_cast<int>(scene->materials.size()) - 1;
}

// A textured grid quad as its own mesh and material, with its own texture of
// about texels_per_metre along both axes (at least 16 texels a side): no
// other surface shows this content.
void AddUniqueQuad(Scene* scene, SceneRng& rng, const Eigen::Vector3d& origin, const Eigen::Vector3d& axis_u,
                   const Eigen::Vector3d& axis_v, int nu, int nv, double texels_per_metre, const std::string& name) {
  Mesh mesh;
  AddGridQuad(&mesh, origin, axis_u, axis_v, nu, nv);
  const int width = std::clamp(static_cast<int>(std::lround(axis_u.norm() * texels_per_metre)), 16, 4096);
  const int height = std::clamp(static_cast<int>(std::lround(axis_v.norm() * texels_per_metre)), 16, 4096);
  mesh.material = AddTexturedMaterial(scene, MakeRichTexture(rng, width, height, name));
  scene->meshes.push_back(std::move(mesh));
}

// Axis-aligned box standing on the ground: its four sides and its top, each
// its own grid quad with its own texture (AddUniqueQuad), so that no two faces
// of a box, nor of two boxes, look alike.
void AddBox(Scene* scene, SceneRng& rng, const Eigen::Vector3d& min, const Eigen::Vector3d& max, int cells,
            double texels_per_metre, const std::string& name) {
  const Eigen::Vector3d d = max - min;
  const Eigen::Vector3d ex(d.x(), 0, 0), ey(0, d.y(), 0), ez(0, 0, d.z());
  AddUniqueQuad(scene, rng, min, ex, ey, cells, cells, texels_per_metre, name + "_front");
  AddUniqueQuad(scene, rng, min + ez, ex, ey, cells, cells, texels_per_metre, name + "_back");
  AddUniqueQuad(scene, rng, min, ez, ey, cells, cells, texels_per_metre, name + "_left");
  AddUniqueQuad(scene, rng, min + ex, ez, ey, cells, cells, texels_per_metre, name + "_right");
  AddUniqueQuad(scene, rng, min + ey, ex, ez, cells, cells, texels_per_metre, name + "_top");
}

// UV sphere with nlat x nlon cells.
Mesh MakeSphere(const Eigen::Vector3d& center, double radius, int nlat, int nlon) {
  Mesh mesh;
  for (int j = 0; j <= nlat; ++j) {
    const double theta = M_PI * j / nlat;
    for (int i = 0; i <= nlon; ++i) {
      const double phi = 2 * M_PI * i / nlon;
      const Eigen::Vector3d n(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
      mesh.positions_in_world.push_back((center + radius * n).cast<float>());
      mesh.uvs.emplace_back(static_cast<float>(i) / nlon, static_cast<float>(j) / nlat);
    }
  }
  for (int j = 0; j < nlat; ++j) {
    for (int i = 0; i < nlon; ++i) {
      const uint32_t a = j * (nlon + 1) + i, b = a + 1, c = a + nlon + 1, e = c + 1;
      mesh.indices.insert(mesh.indices.end(), {a, b, e, a, e, c});
    }
  }
  return mesh;
}

// An axis-aligned quad [x0, x1] x [y0, y1] on the plane z = 0 of one
// colour: two triangles (board squares and margins).
void AddPlaneQuad(Mesh* mesh, double x0, double y0, double x1, double y1, const Eigen::Vector4f& color) {
  const uint32_t base = static_cast<uint32_t>(mesh->positions_in_world.size());
  mesh->positions_in_world.emplace_back(float(x0), float(y0), 0.f);
  mesh->positions_in_world.emplace_back(float(x1), float(y0), 0.f);
  mesh->positions_in_world.emplace_back(float(x1), float(y1), 0.f);
  mesh->positions_in_world.emplace_back(float(x0), float(y1), 0.f);
  for (int k = 0; k < 4; ++k) mesh->colors.push_back(color);
  mesh->indices.insert(mesh->indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

// The courtyard's ground (y = 0) and four walls facing inward, each its own texture.
void AddGroundAndWalls(Scene* scene, SceneRng& rng, const CourtyardOptions& options) {
  const double size = options.size, half = size / 2, h = options.wall_height;
  const int tex = options.texture_size;
  {
    Mesh ground;
    AddGridQuad(&ground, Eigen::Vector3d(-half, 0, -half), Eigen::Vector3d(size, 0, 0),
                Eigen::Vector3d(0, 0, size), 100, 100);
    ground.material = AddTexturedMaterial(scene, MakeRichTexture(rng, tex, tex, "ground"));
    scene->meshes.push_back(std::move(ground));
  }
  // Walls are seen from closer than the ground: 1.5 times its texel density.
  const int wall_tex_w = tex * 3 / 2;
  const int wall_tex_h = std::max(64, static_cast<int>(wall_tex_w * h / size));
  const Eigen::Vector3d corners[4] = {{-half, 0, -half}, {half, 0, -half}, {half, 0, half}, {-half, 0, half}};
  for (int w = 0; w < 4; ++w) {
    Mesh wall;
    AddGridQuad(&wall, corners[w], corners[(w + 1) % 4] - corners[w], Eigen::Vector3d(0, h, 0), 96, 24);
    wall.material = AddTexturedMaterial(scene, MakeRichTexture(rng, wall_tex_w, wall_tex_h, "wall" + std::to_string(w)));
    scene->meshes.push_back(std::move(wall));
  }
}

// Orbit ring at 0.3 size around (0, 1.2, 0), the walk along z = -0.15 size at
// eye height, the random shell [0.2, 0.4] size.
ViewHint CourtyardHint(const CourtyardOptions& options) {
  const double size = options.size, half = size / 2;
  ViewHint hint;
  hint.center = Eigen::Vector3d(0, 1.2, 0);
  hint.orbit_radius = 0.3 * size;
  hint.walk_start = Eigen::Vector3d(-half + 1.5, 1.6, -0.15 * size);
  hint.walk_end = Eigen::Vector3d(half - 7.0, 1.6, -0.15 * size);
  hint.shell_min = 0.2 * size;
  hint.shell_max = 0.4 * size;
  hint.min_depth = kCourtyardMinDepth;
  return hint;
}

}  // namespace

Scene MakeCourtyardScene(uint64_t seed, const CourtyardOptions& options) {
  SceneRng rng(seed);
  Scene scene;
  scene.name = "builtin:courtyard";
  scene.background = Eigen::Vector3f(0.55f, 0.7f, 0.9f);
  const double size = options.size, half = size / 2;
  const int tex = options.texture_size;

  AddGroundAndWalls(&scene, rng, options);

  // The orbit ring (radius 0.3 size) and the walk corridor (z = -0.15 size)
  // stay free of objects, and so does a band inside the ring where an object
  // would fill the views looking inward (PlaceTrajectory checks the rest).
  const double orbit_radius = 0.3 * size;
  const double walk_z = -0.15 * size;
  const int object_tex = std::max(64, tex / 4);
  const auto free_spot = [&](double x, double z, double r) {
    const double d = std::hypot(x, z);
    return (d < orbit_radius - r - kCourtyardMinDepth - 0.5 || d > orbit_radius + r + 1.2) && std::abs(z - walk_z) > r + 1.0 &&
           std::abs(x) < half - r - 0.3 && std::abs(z) < half - r - 0.3;
  };
  const auto place = [&](double r, double* x, double* z) {
    for (int attempt = 0; attempt < 1000; ++attempt) {
      *x = rng.Uniform(-half, half);
      *z = rng.Uniform(-half, half);
      if (free_spot(*x, *z, r)) return true;
    }
    return false;
  };
  for (int b = 0; b < 10; ++b) {
    const double sx = rng.Uniform(0.6, 2.5), sz = rng.Uniform(0.6, 2.5);
    const double sy = b < 4 ? rng.Uniform(3, 5) : rng.Uniform(0.5, 2.2);  // A few pillars.
    double x, z;
    if (!place(0.5 * std::hypot(sx, sz), &x, &z)) continue;
    AddBox(&scene, rng, Eigen::Vector3d(x - sx / 2, 0, z - sz / 2), Eigen::Vector3d(x + sx / 2, sy, z + sz / 2), 8,
           object_tex / 2.5, "box" + std::to_string(b));
  }
  // Spheres take the rest of the triangle budget.
  const int num_spheres = 8;
  const int remaining = std::max(0, options.target_triangles - static_cast<int>(scene.NumTriangles()));
  const int per_sphere = remaining / num_spheres;
  const int nlat = std::max(8, static_cast<int>(std::sqrt(per_sphere / 4.0)));
  for (int s = 0; s < num_spheres; ++s) {
    const double r = rng.Uniform(0.4, 1.2);
    double x, z;
    if (!place(r, &x, &z)) continue;
    Mesh sphere = MakeSphere(Eigen::Vector3d(x, r + rng.Uniform(0, 1.0), z), r, nlat, 2 * nlat);
    sphere.material = AddTexturedMaterial(&scene, MakeRichTexture(rng, object_tex, object_tex / 2, "sphere" + std::to_string(s)));
    scene.meshes.push_back(std::move(sphere));
  }

  scene.view_hint = CourtyardHint(options);
  return scene;
}

Scene MakeFacadeScene(uint64_t seed, const CourtyardOptions& options) {
  SceneRng rng(seed ^ 0x666163616465ull);
  Scene scene;
  scene.name = "builtin:facade";
  scene.background = Eigen::Vector3f(0.55f, 0.7f, 0.9f);
  AddGroundAndWalls(&scene, rng, options);
  // One window texture: rich panes behind a frame and a cross of bars.
  const int tex_w = std::max(32, options.texture_size / 8), tex_h = tex_w * 7 / 6;
  Texture window = MakeRichTexture(rng, tex_w, tex_h, "window");
  const uint8_t frame[3] = {245, 245, 240};
  const int bar = std::max(2, tex_w / 12);
  for (int y = 0; y < tex_h; ++y) {
    for (int x = 0; x < tex_w; ++x) {
      const bool on_frame = x < bar || y < bar || x >= tex_w - bar || y >= tex_h - bar ||
                            std::abs(2 * x - tex_w) < bar || std::abs(2 * y - tex_h) < bar;
      if (!on_frame) continue;
      uint8_t* p = &window.rgba[(static_cast<size_t>(y) * tex_w + x) * 4];
      std::copy(frame, frame + 3, p);
    }
  }
  const int window_material = AddTexturedMaterial(&scene, std::move(window));
  const double half = options.size / 2, width = 1.2, height = 1.4, spacing = 2.0;
  const Eigen::Vector3d corners[4] = {{-half, 0, -half}, {half, 0, -half}, {half, 0, half}, {-half, 0, half}};
  Mesh windows;
  windows.material = window_material;
  int count = 0;
  for (int w = 0; w < 4; ++w) {
    const Eigen::Vector3d along = (corners[(w + 1) % 4] - corners[w]).normalized();
    const Eigen::Vector3d inward = Eigen::Vector3d::UnitY().cross(along);  // Toward the centre.
    // Columns centred on the wall, at least 1.5 m from its ends.
    const int columns = static_cast<int>((options.size - 3 - width) / spacing) + 1;
    const double first = 0.5 * (options.size - (columns - 1) * spacing - width);
    for (int column = 0; column < columns; ++column) {
      const double s = first + column * spacing;
      for (double bottom = 1.2; bottom + height <= options.wall_height - 0.4; bottom += 2.4) {
        const Eigen::Vector3d origin = corners[w] + s * along + Eigen::Vector3d(0, bottom, 0) + 0.02 * inward;
        AddGridQuad(&windows, origin, width * along, Eigen::Vector3d(0, height, 0), 1, 1);
        ++count;
      }
    }
  }
  scene.meshes.push_back(std::move(windows));
  scene.repetition = std::to_string(count) + " identical windows (one texture)";
  scene.view_hint = CourtyardHint(options);
  return scene;
}

Scene MakeChessboardScene(int cols, int rows, double square) {
  Scene scene;
  scene.name = "builtin:chessboard";
  scene.background = Eigen::Vector3f(0.5f, 0.5f, 0.5f);
  scene.up_in_world = -Eigen::Vector3d::UnitZ();  // Toward the viewing side.
  Mesh mesh;
  const Eigen::Vector4f black(0, 0, 0, 1), white(1, 1, 1, 1);
  const auto add_quad = [&](double x0, double y0, double x1, double y1, const Eigen::Vector4f& color) {
    AddPlaneQuad(&mesh, x0, y0, x1, y1, color);
  };
  // Squares (a, b), a in [0, cols], b in [0, rows], span [(a - 1) s, a s] x
  // [(b - 1) s, b s]; square (1, 1) touches corner 0 along +x, +y: black.
  for (int b = 0; b <= rows; ++b) {
    for (int a = 0; a <= cols; ++a) {
      add_quad((a - 1) * square, (b - 1) * square, a * square, b * square,
               (a + b) % 2 == 0 ? black : white);
    }
  }
  // White margin, one square wide, as four strips.
  const double x0 = -2 * square, x1 = (cols + 1) * square, y0 = -2 * square, y1 = (rows + 1) * square;
  add_quad(x0, y0, x1, -square, white);
  add_quad(x0, rows * square, x1, y1, white);
  add_quad(x0, -square, -square, rows * square, white);
  add_quad(cols * square, -square, x1, rows * square, white);
  scene.meshes.push_back(std::move(mesh));

  PlacedTarget target;
  target.board.kind = BoardSpec::Kind::kChessboard;
  target.board.chessboard = ChessboardSpec{cols, rows, square};
  scene.target = target;

  ViewHint hint;
  hint.center = Eigen::Vector3d(0.5 * (cols - 1) * square, 0.5 * (rows - 1) * square, 0);
  const double extent = std::max(cols + 1, rows + 1) * square;
  hint.orbit_radius = 1.5 * extent;
  hint.walk_start = hint.center + Eigen::Vector3d(0, 0, -3 * extent);
  hint.walk_end = hint.center + Eigen::Vector3d(0, 0, -1.2 * extent);
  hint.shell_min = 1.0 * extent;
  hint.shell_max = 2.0 * extent;
  hint.min_depth = 2 * square;
  scene.view_hint = hint;
  return scene;
}

namespace {

// Adds one ChArUco board (texture, grid quad, one-square white margin) in
// the board's frame mapped by world_from_face: inner corner (i, j) at
// world_from_face * (i * square, j * square, 0), marker ids from
// first_marker_id.
void AddCharucoBoard(Scene* scene, int squares_x, int squares_y, double square, double marker, int dictionary,
                     int px_per_square, int first_marker_id, const Rigid3d& world_from_face, const std::string& name) {
  const cv::Ptr<cv::aruco::CharucoBoard> board = cv::aruco::CharucoBoard::create(
      squares_x, squares_y, static_cast<float>(square), static_cast<float>(marker),
      cv::aruco::getPredefinedDictionary(dictionary));
  // draw() takes each marker's image from board->ids.
  for (int& id : board->ids) id += first_marker_id;
  cv::Mat image;
  board->draw(cv::Size(squares_x * px_per_square, squares_y * px_per_square), image, 0, 1);
  Texture texture;
  texture.width = image.cols;
  texture.height = image.rows;
  texture.name = name;
  texture.rgba.resize(static_cast<size_t>(image.cols) * image.rows * 4);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      uint8_t* p = &texture.rgba[(static_cast<size_t>(y) * image.cols + x) * 4];
      p[0] = p[1] = p[2] = image.at<uint8_t>(y, x);
      p[3] = 255;
    }
  }
  texture.sampler.wrap_s = texture.sampler.wrap_t = Sampler::kClampToEdge;
  // Texture row 0 (t = 0) at y = -square: the printed board's top edge.
  Mesh board_mesh;
  AddGridQuad(&board_mesh, Eigen::Vector3d(-square, -square, 0), Eigen::Vector3d(squares_x * square, 0, 0),
              Eigen::Vector3d(0, squares_y * square, 0), squares_x, squares_y);
  board_mesh.material = AddTexturedMaterial(scene, std::move(texture));
  // White margin, one square wide, as four strips.
  Mesh margin;
  const Eigen::Vector4f white(1, 1, 1, 1);
  const auto add_quad = [&](double x0, double y0, double x1, double y1) {
    AddPlaneQuad(&margin, x0, y0, x1, y1, white);
  };
  const double x0 = -2 * square, x1 = squares_x * square, y0 = -2 * square, y1 = squares_y * square;
  add_quad(x0, y0, x1, -square);
  add_quad(x0, (squares_y - 1) * square, x1, y1);
  add_quad(x0, -square, -square, (squares_y - 1) * square);
  add_quad((squares_x - 1) * square, -square, x1, (squares_y - 1) * square);
  for (Mesh* mesh : {&board_mesh, &margin}) {
    for (Eigen::Vector3f& position : mesh->positions_in_world) {
      position = (world_from_face * position.cast<double>()).cast<float>();
    }
    scene->meshes.push_back(std::move(*mesh));
  }
}

PlacedTarget CharucoTarget(BoardSpec::Kind kind, int squares_x, int squares_y, double square, double marker,
                           int dictionary, const std::string& dictionary_name) {
  PlacedTarget target;
  target.board.kind = kind;
  target.board.charuco = CharucoSpec{squares_x, squares_y, square, marker, dictionary, dictionary_name};
  return target;
}

}  // namespace

Scene MakeCharucoScene(int squares_x, int squares_y, double square, double marker, int dictionary,
                       const std::string& dictionary_name, int px_per_square) {
  Scene scene;
  scene.name = "builtin:charuco";
  scene.background = Eigen::Vector3f(0.5f, 0.5f, 0.5f);
  scene.up_in_world = -Eigen::Vector3d::UnitZ();
  AddCharucoBoard(&scene, squares_x, squares_y, square, marker, dictionary, px_per_square, 0, Rigid3d(), "charuco");
  scene.target =
      CharucoTarget(BoardSpec::Kind::kCharuco, squares_x, squares_y, square, marker, dictionary, dictionary_name);

  ViewHint hint;
  hint.center = Eigen::Vector3d(0.5 * (squares_x - 2) * square, 0.5 * (squares_y - 2) * square, 0);
  const double extent = std::max(squares_x, squares_y) * square;
  hint.orbit_radius = 1.5 * extent;
  hint.walk_start = hint.center + Eigen::Vector3d(0, 0, -3 * extent);
  hint.walk_end = hint.center + Eigen::Vector3d(0, 0, -1.2 * extent);
  hint.shell_min = 1.0 * extent;
  hint.shell_max = 2.0 * extent;
  hint.min_depth = 2 * square;
  scene.view_hint = hint;
  return scene;
}

Scene MakeCharucoCubeScene(int squares_x, int squares_y, double square, double marker, int dictionary,
                           const std::string& dictionary_name, int px_per_square) {
  Scene scene;
  scene.name = "builtin:charuco-cube";
  scene.background = Eigen::Vector3f(0.5f, 0.5f, 0.5f);
  scene.up_in_world = Eigen::Vector3d::UnitZ();  // Face 0 is the floor.
  const PlacedTarget target = CharucoTarget(BoardSpec::Kind::kCharucoCube, squares_x, squares_y, square, marker,
                                            dictionary, dictionary_name);
  const int num_markers = target.board.charuco.NumMarkers();
  for (int f = 0; f < target.board.NumFaces(); ++f) {
    AddCharucoBoard(&scene, squares_x, squares_y, square, marker, dictionary, px_per_square, f * num_markers,
                    target.board.TargetFromFace(f), "charuco_face" + std::to_string(f));
  }
  scene.target = target;

  ViewHint hint;
  const double extent = (std::max(squares_x, squares_y) + 2) * square;
  hint.center = Eigen::Vector3d::Constant(0.4 * extent);
  hint.orbit_radius = 2.0 * extent;
  hint.walk_start = hint.center + Eigen::Vector3d::Constant(3 * extent / std::sqrt(3.0));
  hint.walk_end = hint.center + Eigen::Vector3d::Constant(1.5 * extent / std::sqrt(3.0));
  hint.shell_min = 1.5 * extent;
  hint.shell_max = 2.5 * extent;
  hint.min_depth = 2 * square;
  scene.view_hint = hint;
  return scene;
}

}  // namespace mvg::synth
