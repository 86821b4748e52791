# Issue #16: interrupts, output transactions, the bad-input matrix.
mvg_add_test(atomic_file_test SOURCES reliability/atomic_file_test.cc LIBS mvg_util mvg_test_util)
mvg_add_test(interrupt_test SOURCES reliability/interrupt_test.cc LIBS mvg_test_util)
add_dependencies(interrupt_test mvg-render mvg-calibrate mvg-bundle mvg-essential mvg-pnp mvg-triangulate mvg-model
                 mvg-match mvg-sfm mvg-eval twoview-synth)
mvg_add_test(bad_input_test SOURCES reliability/bad_input_test.cc LIBS mvg_test_util)
add_dependencies(bad_input_test mvg-model mvg-render mvg-calibrate mvg-essential mvg-pnp mvg-triangulate mvg-bundle
                 mvg-match mvg-sfm mvg-eval twoview-synth)
# Degenerate geometry (planes, lines, one centre, one view) through mvg-essential, mvg-pnp, mvg-triangulate, mvg-sfm.
mvg_add_test(degenerate_geometry_test SOURCES reliability/degenerate_geometry_test.cc
             LIBS mvg_twoview_synthetic mvg_test_util)
add_dependencies(degenerate_geometry_test mvg-essential mvg-pnp mvg-triangulate mvg-sfm)
