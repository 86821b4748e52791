// COLMAP 3.8's feature database (database.db, SQLite 3) read into and written
// from mvg's scene types, so that our tools run on COLMAP's features and
// matches and `colmap mapper` runs on ours.
//
// Tables (COLMAP 3.8's schema, written verbatim; docs/formats.md):
//   cameras(camera_id, model, width, height, params BLOB float64[], prior_focal_length)
//   images(image_id, name, camera_id, prior_qw..prior_tz)   priors are not kept (written NULL)
//   keypoints(image_id, rows, cols, data BLOB float32[rows x cols])
//       cols 2: x y; 4: x y scale orientation; 6: x y a11 a12 a21 a22 (affine shape)
//   descriptors(image_id, rows, cols, data BLOB uint8[rows x cols])
//   matches(pair_id, rows, cols = 2, data BLOB uint32[rows x 2])
//   two_view_geometries(pair_id, rows, cols = 2, data BLOB uint32[rows x 2] (inliers), config,
//                       F, E, H BLOB float64[9] row-major, qvec float64[4] w first, tvec float64[3])
// pair_id = 2147483647 * image_id1 + image_id2 with image_id1 < image_id2; the
// columns of a pair's matrices are in that order. All blobs are row-major,
// little-endian. Keypoints are in COLMAP's pixel convention (the first pixel's
// centre at (0.5, 0.5)), which is ours, so positions are not shifted.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "lib/camera/camera.h"
#include "lib/io/features.h"
#include "lib/twoview/types.h"

namespace mvg {

struct ColmapDatabase {
  std::map<camera_t, Camera> cameras;
  // COLMAP's prior_focal_length flag (focal length from EXIF or given).
  std::set<camera_t> cameras_with_prior_focal_length;
  // Images (id, camera id, name, keypoints, descriptors) and the matches
  // table as pairs in pair_id order.
  FeatureMatches features;
  // The two_view_geometries table in pair_id order. num_in_front is not
  // stored by COLMAP and reads as 0.
  std::vector<TwoViewGeometry> geometries;
};

// COLMAP's image pair id (database.h: ImagePairToPairId): the smaller id first.
constexpr uint64_t kColmapMaxNumImages = 2147483647;
uint64_t ColmapPairId(image_t image_id1, image_t image_id2);
std::pair<image_t, image_t> ColmapPairIdToImages(uint64_t pair_id);

// Reads every table. False with "FILE: TABLE ID: what" on a file that is not a
// COLMAP database, unknown camera models, wrong parameter counts, blobs whose
// size disagrees with rows x cols, keypoint layouts other than 2/4/6 columns,
// descriptor rows that disagree with the keypoints, pairs naming unknown
// images, and match indices out of range.
bool ReadColmapDatabase(const std::string& path, ColmapDatabase* database, std::string* error);

// Writes a new database with COLMAP 3.8's schema (an existing file at `path`
// is replaced, atomically: a temporary database beside it is renamed into
// place). Pairs and geometries whose first image id is the larger are stored
// swapped, as COLMAP does (matches' columns swapped; F and E transposed, H
// inverted, cam2_from_cam1 inverted). Keypoints are written with 4 columns
// (x, y, scale, orientation) when the image has a shape, else 2. False with
// the reason on inconsistent input (FeatureMatches::Validate, an image whose
// camera is missing, ids >= 2^31 - 1) or an SQLite error.
bool WriteColmapDatabase(const ColmapDatabase& database, const std::string& path, std::string* error);

// The verified matches as a FeatureMatches: the database's images, and for
// every geometry with inliers a pair holding them (in geometry order).
FeatureMatches VerifiedMatches(const ColmapDatabase& database);

}  // namespace mvg
