// Triangulation of tracks into a Reconstruction whose images have known
// cam_from_world, with COLMAP point_triangulator's filters: triangulation
// angle, reprojection error, cheirality.
#pragma once

#include <vector>

#include "lib/scene/reconstruction.h"

namespace mvg {

enum class TriangulationMethod {
  kDlt,       // TriangulateDlt on all views
  kMidpoint,  // TriangulateMidpoint on all views
  kOptimal,   // TriangulateOptimal (Lindstrom) for two views; DLT for more
};

struct TrackTriangulationOptions {
  TriangulationMethod method = TriangulationMethod::kDlt;
  // A point is kept if some pair of its views sees it under at least this
  // angle (COLMAP: 1.5 deg).
  double min_tri_angle_deg = 1.5;
  // Observations reprojecting farther than this are dropped (worst first,
  // re-triangulating each time) while at least two remain.
  double max_reprojection_error_px = 4.0;
  // Ceres refinement of each point on the pixel reprojection error.
  bool refine = true;
  int num_threads = 0;  // 0: every core (ResolveNumThreads); results do not depend on it.

  // Throws std::invalid_argument naming the bad field and value.
  void Check() const;
};

struct TrackTriangulationStats {
  size_t num_tracks = 0;
  size_t num_points = 0;            // Points added.
  size_t num_observations = 0;      // Observations of the added points.
  size_t num_dropped_observations = 0;
  size_t num_rejected_failed = 0;       // Solver failure (parallel rays, ...).
  size_t num_rejected_cheirality = 0;
  size_t num_rejected_reprojection = 0; // Fewer than 2 observations left.
  size_t num_rejected_angle = 0;
  double mean_reprojection_error_px = 0;
};

// Triangulates every track (elements must refer to existing images and 2D
// points of `reconstruction` that have no point3D yet; throws
// std::invalid_argument otherwise) and adds the points that pass the
// filters, in track order, so the ids are deterministic whatever
// num_threads. Point3D::error is the mean reprojection error.
TrackTriangulationStats TriangulateTracks(const TrackTriangulationOptions& options,
                                          const std::vector<std::vector<TrackElement>>& tracks,
                                          Reconstruction* reconstruction);

}  // namespace mvg
