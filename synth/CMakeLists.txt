# mvg_synth: the GPU-free rendering rig (OSMesa/llvmpipe) and its ground-truth writers.
# Links libOSMesa only, never libGL: libOSMesa exports the GL entry points itself.
find_library(MVG_OSMESA_LIBRARY NAMES OSMesa REQUIRED)
find_path(MVG_OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs aruco)

add_library(mvg_synth
  scene.cc
  procedural.cc
  gltf_scene.cc
  gl_renderer.cc
  view_renderer.cc
  trajectory.cc
  ray_caster.cc
  ground_truth.cc
  dataset.cc
  manifest.cc)
target_include_directories(mvg_synth SYSTEM PRIVATE ${MVG_OSMESA_INCLUDE_DIR})
target_link_libraries(mvg_synth
  PUBLIC mvg_io mvg_png mvg_scene mvg_camera mvg_geometry mvg_target mvg_util Threads::Threads
  PRIVATE ${MVG_OSMESA_LIBRARY} TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs opencv_aruco)
