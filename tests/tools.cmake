# The command-line vocabulary (docs/cli.md) over every tool's --help.
mvg_add_test(cli_vocabulary_test SOURCES tools/cli_vocabulary_test.cc LIBS mvg_test_util)
add_dependencies(cli_vocabulary_test mvg-model mvg-render mvg-calibrate mvg-essential mvg-pnp mvg-triangulate mvg-sfm mvg-match)
