// ChArUco board detection (OpenCV 4.6's aruco module), in COLMAP's pixel
// convention.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "lib/calib/target.h"

namespace mvg {

struct CharucoDetection {
  std::vector<int> corner_ids;             // ChArUco corner ids (CharucoSpec::CornerPoints() indices), ascending.
  std::vector<Eigen::Vector2d> corners_px;  // Same order, COLMAP pixel convention.
  int num_markers = 0;                     // Markers found.
};

// Finds the board's markers (cv::aruco::detectMarkers, then
// refineDetectedMarkers against the board layout), interpolates the inner
// corners between them (cv::aruco::interpolateCornersCharuco with the local
// homography of the two adjacent markers: a corner needs both), and refines
// each with cv::cornerSubPix to 1e-5 px on a copy of the image whose
// detected markers are painted over with the paper's white, so that the
// markers' edges do not pull it and the window can be a third of the
// projected square spacing (2 to 10 px half-width), as for chessboards.
// Corners whose window would leave the image, or that move by more than
// the window, are dropped. A partly visible board gives the corners it
// shows. Returns the number of corners found (0 when no marker is found).
int DetectCharuco(const cv::Mat& image, const CharucoSpec& spec, CharucoDetection* detection);

// The same for the three faces of a ChArUco cube: the markers are detected
// once (over the whole dictionary), refined against each face's board, and
// each face's corners interpolated from its own markers and refined as
// above; corner_ids are CharucoCubeSpec::CornerPoints() indices (face f's
// corner k is f * face.NumCorners() + k), ascending.
int DetectCharucoCube(const cv::Mat& image, const CharucoCubeSpec& spec, CharucoDetection* detection);

// The printed board as cv::aruco::CharucoBoard::draw renders it:
// squares_x * px_per_square by squares_y * px_per_square pixels, 8-bit grey,
// no margin, square (a, b) covering pixels [a p, (a + 1) p) x [b p, (b + 1) p).
cv::Mat DrawCharucoBoard(const CharucoSpec& spec, int px_per_square);

// Whether the target points span the plane: some point is farther than
// min_distance from the line through the two farthest apart (Zhang's
// homography needs 4 points not on one line).
bool PointsSpanPlane(const std::vector<Eigen::Vector3d>& target_points, double min_distance);

// Whether the target points span space (DLT resectioning needs 6 points not
// on one plane): they span a plane, and some point is farther than
// min_distance from the plane through the two farthest apart and the point
// farthest from their line.
bool PointsSpanSpace(const std::vector<Eigen::Vector3d>& target_points, double min_distance);

}  // namespace mvg
