# File formats: COLMAP models and databases, BAL, PLY, depth maps, the
# keypoints-and-matches, geometries, correspondences and poses files
# (docs/formats.md). Depends on scene and util only.
find_package(SQLite3 REQUIRED)
add_library(mvg_io
  colmap_model.cc
  colmap_database.cc
  depth_map.cc
  bal.cc
  ply.cc
  features.cc
  image_header.cc)
target_link_libraries(mvg_io PUBLIC mvg_scene mvg_util PRIVATE SQLite::SQLite3)

# PNG writing through OpenCV (png.h): its own target so that mvg_io itself
# stays free of OpenCV.
add_library(mvg_png png.cc)
target_link_libraries(mvg_png PUBLIC mvg_util opencv_core PRIVATE opencv_imgcodecs)
