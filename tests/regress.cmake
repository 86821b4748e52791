# The regression against COLMAP (scripts/colmap-regress) and the batch's
# distributed runs (scripts/batch/): shell tests over the built tools.
# `ctest -L regress` runs both, `ctest -L distributed` the Slurm/parallel one.
add_test(NAME Regress.MvgAgainstColmap
  COMMAND bash ${CMAKE_SOURCE_DIR}/tests/regress/colmap_regress_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(Regress.MvgAgainstColmap PROPERTIES LABELS regress TIMEOUT 600)
# Starts its own munged, slurmctld and slurmd: needs root; fails (not skips) without.
add_test(NAME Regress.DistributedBatch
  COMMAND bash ${CMAKE_SOURCE_DIR}/tests/regress/distributed_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(Regress.DistributedBatch PROPERTIES LABELS "regress;distributed" TIMEOUT 900 RUN_SERIAL TRUE)
# report.json -> report.md round trip and the report's fields (no COLMAP run).
add_test(NAME Regress.ReportRoundTrip COMMAND bash ${CMAKE_SOURCE_DIR}/tests/regress/report_test.sh ${CMAKE_SOURCE_DIR})
# The batch Makefile redoes only what changed (its rendering targets; no COLMAP).
add_test(NAME Regress.BatchIncremental
  COMMAND bash ${CMAKE_SOURCE_DIR}/tests/regress/batch_incremental_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(Regress.BatchIncremental PROPERTIES LABELS regress TIMEOUT 300)
