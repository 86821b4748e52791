# Camera calibration: Ceres refinement (no OpenCV) in mvg_calib; chessboard
# and ChArUco detection and plots (OpenCV) in mvg_calib_cv.
# mvg_target: the calibration target type, shared with the renderer (synth),
# which must not link Ceres.
add_library(mvg_target target.cc)
target_link_libraries(mvg_target PUBLIC mvg_geometry mvg_util Eigen3::Eigen)
add_library(mvg_calib calibrate.cc)
target_link_libraries(mvg_calib PUBLIC mvg_target mvg_camera mvg_solvers mvg_util Ceres::ceres)

add_library(mvg_calib_cv chessboard.cc charuco.cc board_view.cc plots.cc)
# opencv_aruco (OpenCV 4.6's contrib module, in libopencv-dev) is not among
# the top-level find_package components; its imported target is defined by
# OpenCVConfig all the same.
target_link_libraries(mvg_calib_cv PUBLIC mvg_calib mvg_util mvg_png ${OpenCV_LIBS} opencv_aruco)
target_include_directories(mvg_calib_cv PUBLIC ${OpenCV_INCLUDE_DIRS})
