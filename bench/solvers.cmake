# lib/solvers beside OpenCV's counterparts on the same instances.
mvg_add_bench(solvers_bench SOURCES solvers_bench.cc LIBS mvg_solvers ${OpenCV_LIBS})
