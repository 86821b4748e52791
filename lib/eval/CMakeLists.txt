# Evaluation: ground-truth match scoring, model comparison (docs/eval.md) and
# keypoint accuracy against another extractor and a reference model (docs/match.md).
add_library(mvg_eval
  match_scoring.cc
  model_comparison.cc
  keypoint_accuracy.cc)
target_link_libraries(mvg_eval PUBLIC mvg_io mvg_estimators mvg_robust mvg_solvers mvg_scene mvg_camera mvg_geometry mvg_util)

# mvg-eval's PNG plots: their own target so that mvg_eval stays free of OpenCV.
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
add_library(mvg_eval_plots plots.cc)
target_link_libraries(mvg_eval_plots PUBLIC mvg_eval mvg_png PRIVATE opencv_core opencv_imgproc)
