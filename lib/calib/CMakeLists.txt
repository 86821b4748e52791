# Camera calibration: Ceres refinement (no OpenCV) in mvg_calib; chessboard
# detection and plots (OpenCV) in mvg_calib_cv.
add_library(mvg_calib target.cc calibrate.cc)
target_link_libraries(mvg_calib PUBLIC mvg_camera mvg_solvers Ceres::ceres)

add_library(mvg_calib_cv chessboard.cc plots.cc)
target_link_libraries(mvg_calib_cv PUBLIC mvg_calib mvg_util ${OpenCV_LIBS})
target_include_directories(mvg_calib_cv PUBLIC ${OpenCV_INCLUDE_DIRS})
