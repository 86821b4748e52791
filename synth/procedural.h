// Built-in scenes that need no file, deterministic from a seed.
//
// Both are y-up (like glTF), in metres, and use only the seeded generator of
// this file (raw 64-bit draws, no std distributions), so the same seed gives
// the same triangles and texels on every standard library.
#pragma once

#include <cstdint>
#include <string>

#include "synth/scene.h"

namespace mvg::synth {

struct CourtyardOptions {
  double size = 24;          // Side of the square ground, metres.
  double wall_height = 6;
  int texture_size = 2048;   // Ground texture side; walls and objects scale from it.
  int target_triangles = 100000;  // Roughly; the rest of the budget goes to objects.
};

// "courtyard": a walled square (ground at y = 0, centred on the origin) with
// boxes, pillars and spheres inside. Every surface has its own non-repeating
// high-contrast texture (multi-octave noise, blobs, lines, polygons in random
// colours), so that SIFT finds thousands of distinctive features in a view.
Scene MakeCourtyardScene(uint64_t seed, const CourtyardOptions& options = {});

// "facade": a test of repetition on purpose, for matchers and mappers: the
// courtyard's ground and four walls (each its own texture, as there) without
// objects, and on every wall two rows of identical windows, 1.2 x 1.4 m every
// 2 m (80 with the default size), all showing one window texture (frame, bars and rich panes) 2 cm in
// front of the wall. Views of different windows match by appearance, so a
// correct pipeline must reject those matches by geometry. The same view hint
// as the courtyard; scene.repetition says what repeats.
Scene MakeFacadeScene(uint64_t seed, const CourtyardOptions& options = {});

// "chessboard": a planar target with `cols` x `rows` inner corners, squares
// of side `square` metres, and a white margin one square wide. The target
// frame is the world frame (target_from_world = identity): the board lies in
// z = 0 with inner corner (i, j) at (i * square, j * square, 0); the square
// touching the first corner along +x and +y is black. Viewed from z < 0
// looking along +z; up_in_world is -z, so orbits circle above the board. The
// background is mid-grey.
Scene MakeChessboardScene(int cols, int rows, double square);

// "charuco": OpenCV 4.6's ChArUco board (cv::aruco::CharucoBoard::create(
// squares_x, squares_y, square, marker, dictionary), drawn into a texture of
// px_per_square texels per square) with a white margin one square wide, in
// the chessboard scene's frame: inner corner (i, j), ChArUco id
// j * (squares_x - 1) + i, at (i * square, j * square, 0), the top-left
// square (as printed, x right, y down) black at [-square, 0]^2, viewed from
// z < 0. `dictionary` is a cv::aruco::PREDEFINED_DICTIONARY_NAME value,
// dictionary_name its name (recorded in the target).
Scene MakeCharucoScene(int squares_x, int squares_y, double square, double marker, int dictionary,
                       const std::string& dictionary_name, int px_per_square = 64);

// "charuco-cube": a non-planar target, three such ChArUco boards (each with
// its white margin) on the inside of a cube's corner: face f in the plane
// n_f = 0 of the world (= target) frame, (u_f, v_f, n_f) = (x, y, z),
// (y, z, x), (z, x, y) for f = 0, 1, 2, viewed from the positive octant;
// lib/calib's CharucoCubeTargetFromFace(f, square) maps the board frame of
// MakeCharucoScene into it (X = 2 square (u + v) + X_b.x v + X_b.y u -
// X_b.z n), so each margin ends at the shared edges. Face f's markers have
// ids f * (squares_x * squares_y / 2) + (0, 1, ...); the target is a
// kCharucoCube BoardSpec (TargetFromFace gives the three maps), and its
// corner ids run face after face. up_in_world is +z.
Scene MakeCharucoCubeScene(int squares_x, int squares_y, double square, double marker, int dictionary,
                           const std::string& dictionary_name, int px_per_square = 64);

// A deterministic generator for the procedural content: uniform in [0, 1)
// from the top 53 bits of a splitmix64 stream. Never make two draws in the
// arguments of one call: C++ leaves their order unspecified (gcc evaluates a
// call's arguments last to first, clang first to last), so the same --seed
// would render another dataset with another compiler. Where several draws
// feed one value they are named, in statements of their own, in the order
// gcc made them, which every dataset so far was rendered with.
class SceneRng {
 public:
  explicit SceneRng(uint64_t seed) : state_(seed) {}
  uint64_t Next();
  double Uniform(double lo = 0, double hi = 1);
  int UniformInt(int lo, int hi);  // In [lo, hi].

 private:
  uint64_t state_;
};

}  // namespace mvg::synth
