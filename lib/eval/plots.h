// mvg-eval's pictures, as PNG (OpenCV drawing, lib/io/png; no Python).
#pragma once

#include <string>

#include "lib/eval/model_comparison.h"
#include "lib/scene/reconstruction.h"

namespace mvg {

// Writes into `dir` (which must exist):
//   rotation_errors.png  cumulative fraction of images vs rotation error (deg)
//   center_errors.png    cumulative fraction of images vs centre error (% of extent)
//   auc.png              recall of image pairs vs relative-pose error threshold
//                        (deg, 0..max AUC threshold), AUC values in the legend
//   cameras_topdown.png  reference centres (green) and aligned model centres
//                        (red) seen from above (along the reference cameras'
//                        mean up direction), a grey line joining each pair
// False with the file named on a write failure.
bool WriteComparisonPlots(const std::string& dir, const Reconstruction& model, const Reconstruction& reference,
                          const ModelComparison& comparison, std::string* error);

}  // namespace mvg
