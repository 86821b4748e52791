# PNG writing through OpenCV (lib/io/png.h): its own target so that mvg_io
# itself stays free of OpenCV.
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
add_library(mvg_png ${CMAKE_CURRENT_SOURCE_DIR}/io/png.cc)
target_link_libraries(mvg_png PUBLIC mvg_util opencv_core PRIVATE opencv_imgcodecs)
