mvg_add_bench(render_bench SOURCES render_bench.cc LIBS mvg_synth)
