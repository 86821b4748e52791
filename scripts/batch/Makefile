# Batch regression against COLMAP (issue #14): renders every scene of
# SCENES (one line each: NAME and its mvg-render options), runs
# scripts/colmap-regress on each, and collects one summary table.
#
#   make -f scripts/batch/Makefile -j 4                 # every scene, 4 at a time
#   make -f scripts/batch/Makefile scene-orbit-12       # one scene (what Slurm / parallel run)
#   make -f scripts/batch/Makefile summary              # the table from the reports there are
#   make -f scripts/batch/Makefile list                 # scene names, one a line
#
# Variables (defaults): SCENES=scripts/batch/scenes.txt  OUT=build/batch
#   BIN=build/bin  THREADS=1 (per scene, both pipelines; -j gives the parallelism)
#
# Real file dependencies: OUT/NAME/render.args holds a scene's options and is
# rewritten only when its line in SCENES changes; the rendering depends on it and
# on mvg-render; the regression (OUT/NAME/regress/report.json) on the rendering,
# the scripts and the mvg tools. So after an edit only what changed is redone.
# Outputs: OUT/summary.md, OUT/summary.csv, OUT/summary.json (docs/formats.md).
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
SCENES ?= $(ROOT)/scripts/batch/scenes.txt
OUT ?= $(ROOT)/build/batch
BIN ?= $(ROOT)/build/bin
THREADS ?= 1

names := $(shell awk '!/^\#/ && NF {print $$1}' $(SCENES))
reports := $(names:%=$(OUT)/%/regress/report.json)
tools := $(wildcard $(addprefix $(BIN)/mvg-,eval essential triangulate bundle match sfm))
scripts := $(ROOT)/scripts/colmap-regress $(wildcard $(ROOT)/scripts/regress/*.py)

.PHONY: all summary list $(names:%=scene-%) FORCE
.DELETE_ON_ERROR:
.SECONDARY:

all: $(OUT)/summary.md

list:
	@printf '%s\n' $(names)

$(names:%=scene-%): scene-%: $(OUT)/%/regress/report.json

# Rewritten only when the scene's line changed, so its timestamp is the line's.
$(OUT)/%/render.args: FORCE
	@mkdir -p $(@D)
	@awk -v name=$* '!/^#/ && $$1 == name {$$1 = ""; sub(/^ +/, ""); print; found = 1} END {exit !found}' \
	  $(SCENES) > $@.tmp || { echo "error: $(SCENES): no scene $*" >&2; rm -f $@.tmp; exit 1; }
	@cmp -s $@.tmp $@ && rm -f $@.tmp || mv $@.tmp $@

$(OUT)/%/rig/manifest.json: $(OUT)/%/render.args $(BIN)/mvg-render
	rm -rf $(OUT)/$*/rig $(OUT)/$*/rig.tmp
	$(BIN)/mvg-render -q $$(cat $<) --threads $(THREADS) --out $(OUT)/$*/rig.tmp
	mv $(OUT)/$*/rig.tmp $(OUT)/$*/rig

$(OUT)/%/regress/report.json: $(OUT)/%/rig/manifest.json $(scripts) $(tools)
	QUIET=1 BIN=$(BIN) THREADS=$(THREADS) $(ROOT)/scripts/colmap-regress $(OUT)/$*/rig $(OUT)/$*/regress
	@echo "batch: $* done" >&2

$(OUT)/summary.md: $(reports) $(ROOT)/scripts/batch/summary.py
	python3 $(ROOT)/scripts/batch/summary.py $(OUT) $(names)

summary:
	python3 $(ROOT)/scripts/batch/summary.py $(OUT) $(names)
