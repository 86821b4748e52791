# Front door. `make` builds every tool into build/bin; `make test` and
# `make demo` install the Debian packages first, so on a fresh Debian 12
# machine they are all the set-up there is.
BUILD ?= build
PREFIX ?= /usr/local
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: all deps configure build test demo bench install clean regress batch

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

# The regression against COLMAP on the default scene (README): report in
# $(BUILD)/regress/report/report.md and .json, plots beside them.
REGRESS_SCENE ?= --trajectory orbit --views 16 --image-size 640x480 --seed 1
regress: deps build
	rm -rf $(BUILD)/regress/scene
	$(BUILD)/bin/mvg-render -q $(REGRESS_SCENE) --out $(BUILD)/regress/scene
	bash scripts/colmap-regress $(BUILD)/regress/scene $(BUILD)/regress/report

# Both pipelines over the scenes of scripts/batch/scenes.txt, $(JOBS) at a time.
batch: deps build
	$(MAKE) -f scripts/batch/Makefile -j $(JOBS) OUT=$(abspath $(BUILD))/batch BIN=$(abspath $(BUILD))/bin

bench: deps build
	bash scripts/bench.sh $(BUILD)

install: build
	cmake --install $(BUILD) --prefix $(PREFIX)

clean:
	rm -rf $(BUILD)
