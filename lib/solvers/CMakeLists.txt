# Minimal and linear solvers: Eigen and mvg_geometry only (no OpenCV, no
# scene/io; see STYLE.md).
add_library(mvg_solvers
  fundamental.cc
  essential.cc
  essential_5pt.cc
  homography.cc
  p3p.cc
  epnp.cc
  dlt_pnp.cc
  resection.cc
  calibration.cc
  triangulation.cc)
target_link_libraries(mvg_solvers PUBLIC mvg_geometry Eigen3::Eigen)
