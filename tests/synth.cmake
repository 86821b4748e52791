mvg_add_test(synth_test
  SOURCES synth/render_test.cc synth/truth_test.cc synth/gltf_test.cc synth/placement_test.cc synth/texture_test.cc
  LIBS mvg_synth mvg_test_util opencv_core opencv_imgproc opencv_calib3d opencv_features2d)
mvg_add_test(render_tool_test SOURCES synth/mvg_render_test.cc LIBS mvg_synth mvg_test_util)
add_dependencies(render_tool_test mvg-render)
