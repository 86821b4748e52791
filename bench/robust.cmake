# RANSAC essential and PnP, mvg beside OpenCV (bench/robust_bench.cc).
mvg_add_bench(robust_bench SOURCES robust_bench.cc LIBS mvg_sfm ${OpenCV_LIBS})
