# Evaluation: ground-truth match scoring and model comparison (docs/eval.md).
add_library(mvg_eval
  match_scoring.cc
  model_comparison.cc)
target_link_libraries(mvg_eval PUBLIC mvg_io mvg_twoview mvg_robust mvg_scene mvg_camera mvg_geometry)

# mvg-eval's PNG plots: their own target so that mvg_eval stays free of OpenCV.
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
add_library(mvg_eval_plots plots.cc)
target_link_libraries(mvg_eval_plots PUBLIC mvg_eval mvg_png PRIVATE opencv_core opencv_imgproc)
