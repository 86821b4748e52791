// manifest.json of a rendered data set: how it was made (docs/render.md).
// Its own translation unit, so that only this file compiles nlohmann/json.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "lib/camera/camera.h"
#include "synth/dataset.h"
#include "synth/scene.h"

namespace mvg::synth {

// What the dataset files do not say by themselves: the request that made it.
struct ManifestRequest {
  std::string tool = "mvg-render";
  std::string version;
  std::string command_line;
  uint64_t seed = 0;
  std::string scene_source;    // --scene as given
  std::string trajectory;      // orbit, forward, random, cover or poses
  double elevation_deg = 0;    // orbit only
  double orbit_radius = 0;     // orbit only: the radius used
  std::string poses_model;     // trajectory "poses": the model folder
  int64_t triangle_budget = -1;  // the builtin courtyard's, else -1 (not written)
  int64_t texture_size = -1;     // the builtin courtyard's and facade's, else -1
};

// The manifest as JSON text (two-space indent, newline at the end).
std::string ManifestJson(const ManifestRequest& request, const Scene& scene, const std::map<camera_t, Camera>& cameras,
                         const std::vector<ViewSpec>& views, const DatasetOptions& options,
                         const DatasetSummary& summary);

}  // namespace mvg::synth
