# RANSAC essential and PnP, mvg beside OpenCV (bench/robust_bench.cc).
if(TARGET mvg_twoview AND OpenCV_FOUND)
  mvg_add_bench(robust_bench SOURCES robust_bench.cc LIBS mvg_twoview ${OpenCV_LIBS})
endif()
