# Issue #16: interrupts, output transactions, the bad-input matrix.
mvg_add_test(atomic_file_test SOURCES reliability/atomic_file_test.cc LIBS mvg_util mvg_test_util)
mvg_add_test(interrupt_test SOURCES reliability/interrupt_test.cc LIBS mvg_test_util)
add_dependencies(interrupt_test mvg-render mvg-calibrate mvg-bundle mvg-essential mvg-pnp mvg-triangulate mvg-model
                 twoview-synth)
mvg_add_test(bad_input_test SOURCES reliability/bad_input_test.cc LIBS mvg_test_util)
add_dependencies(bad_input_test mvg-model mvg-render mvg-calibrate mvg-essential mvg-pnp mvg-triangulate mvg-bundle
                 twoview-synth)
