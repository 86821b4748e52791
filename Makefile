# Front door. `make` builds every tool into build/bin; `make test` and
# `make demo` install the Debian packages first, so on a fresh Debian 12
# machine they are all the set-up there is.
BUILD ?= build
PREFIX ?= /usr/local
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: all deps configure build test demo bench install clean regress batch test-asan fuzz

all: build

deps:
	@bash scripts/install-deps

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

configure: $(BUILD)/CMakeCache.txt

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: deps build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

demo: deps build
	bash scripts/demo.sh $(BUILD)

# The regression against COLMAP on the default scene (README), the full mvg
# chain when built: report printed, and in $(BUILD)/regress/report/report.md
# and .json, plots beside them.
REGRESS_SCENE ?= --trajectory orbit --views 16 --image-size 640x480 --seed 1
regress: deps build
	rm -rf $(BUILD)/regress/scene
	$(BUILD)/bin/mvg-render -q $(REGRESS_SCENE) --out $(BUILD)/regress/scene
	bash scripts/colmap-regress $(BUILD)/regress/scene $(BUILD)/regress/report
	@cat $(BUILD)/regress/report/report.md

# Both pipelines over the scenes of scripts/batch/scenes.txt, $(JOBS) at a time.
batch: deps build
	$(MAKE) -f scripts/batch/Makefile -j $(JOBS) OUT=$(abspath $(BUILD))/batch BIN=$(abspath $(BUILD))/bin

bench: deps build
	bash scripts/bench.sh $(BUILD)

install: build
	cmake --install $(BUILD) --prefix $(PREFIX)

clean:
	rm -rf $(BUILD)

# The whole suite under AddressSanitizer + UndefinedBehaviorSanitizer, in its
# own build folder; any report fails the test that caused it. clang, because
# its cold ASan build is a third of gcc's (docs/reliability.md).
ASAN_BUILD ?= build-asan
ASAN_CXX ?= clang++-15
# llvm-15's symbolizer, the runtime's own version: with llvm-14's (first on
# PATH) a leak report's symbolization warned on stderr of tools whose
# tests require a quiet stderr.
SANITIZER_ENV = ASAN_SYMBOLIZER_PATH=/usr/lib/llvm-15/bin/llvm-symbolizer \
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=0:check_initialization_order=1 \
	LSAN_OPTIONS=suppressions=$(CURDIR)/scripts/sanitizer/lsan.supp:print_suppressions=0 \
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 MVG_TEST_SMALL=1

test-asan: deps
	cmake -S . -B $(ASAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=$(ASAN_CXX) \
	  -DMVG_SANITIZE=address,undefined -DMVG_BUILD_BENCH=OFF $(CMAKE_FLAGS)
	$(SANITIZER_ENV) cmake --build $(ASAN_BUILD) -j $(JOBS)
	cd $(ASAN_BUILD) && $(SANITIZER_ENV) ctest --output-on-failure -j $(JOBS)

# libFuzzer targets (clang, fuzz/), each run FUZZ_TIME seconds in sequence
# on a corpus seeded from ../shared/data and a small rendered dataset.
FUZZ_BUILD ?= build-fuzz
FUZZ_TIME ?= 60
FUZZ_CXX ?= clang++-15

fuzz: deps
	cmake -S . -B $(FUZZ_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=$(FUZZ_CXX) \
	  -DMVG_FUZZ=ON -DMVG_BUILD_TESTS=OFF -DMVG_BUILD_BENCH=OFF $(CMAKE_FLAGS)
	cmake --build $(FUZZ_BUILD) -j $(JOBS) --target fuzz_targets mvg-render mvg-model
	bash scripts/fuzz $(FUZZ_BUILD) $(FUZZ_TIME)
