# mocap_interp — the two set-up commands are `make demo` and `make test`.
# Each creates its virtual environment (pinned bpy + requirements/dev.txt + requirements/study.txt) on first use.

PYTHON ?= python3
BPY ?= 5.0.1
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-bpy-$(BPY)
# The version matrix (make test-all): latest 4.2 LTS and 4.5 LTS besides $(BPY).
MATRIX := 4.2.23 4.5.15

.PHONY: demo check test test-all test-blender lint format zip validate bench videos report clean

$(STAMP): requirements/dev.txt requirements/study.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check bpy==$(BPY) -r requirements/dev.txt \
		-r requirements/study.txt
	touch $@

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/python tools/demo.py --out out/demo

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

validate: $(STAMP)
	$(BIN)/python tools/extension.py validate

zip: $(STAMP)
	$(BIN)/python tools/extension.py build

# The edit-test loop: lint and the fast bpy-free tests (format, interp, the layout), no Blender, no CLI processes.
check: lint
	$(BIN)/python -m pytest -q tests/test_layout.py tests/format tests/interp -m "not blender and not slow"

test: lint zip
	$(BIN)/python -m pytest

# Only the Blender tests: the bpy-free layers do not depend on the Blender version.
test-blender: $(STAMP)
	$(BIN)/python tools/extension.py build --out $(VENV)/dist
	$(BIN)/python -m pytest -m blender

test-all: test
	@for v in $(MATRIX); do \
		echo "=== bpy $$v ==="; \
		$(MAKE) --no-print-directory test-blender BPY=$$v VENV=.venv-$$(echo $$v | cut -d. -f1,2) || exit 1; \
	done

bench: $(STAMP)
	@for f in benchmarks/bench_*.py; do echo "=== $$f ==="; $(BIN)/python $$f || exit 1; done

# The study's videos: 135_06, N = 40, input + one method superimposed, 1280x720, 30 fps; then the clip's
# Reduce Keys result (POSES, 4.8 % of the keys) superimposed on the capture, on REDUCED_FRAMES.
MOCAP ?= ../shared/mocap
VIDEO_METHODS ?= bezier_euler slerp bezier_slerp
VIDEO_ARGS ?=
REDUCED_FRAMES ?= 600-1200
videos: $(STAMP)
	@mkdir -p out/videos
	@start=$$(date +%s); for m in $(VIDEO_METHODS); do \
		log=out/videos/135_06-input-$$m-N40.log; \
		$(BIN)/python cli.py render --asf $(MOCAP)/135-martialArts.asf --amc $(MOCAP)/135_06-martialArts.amc \
			-N 40 --methods $$m --layout superimposed --out out/videos/135_06-input-$$m-N40.mp4 \
			--no-progress $(VIDEO_ARGS) > $$log 2>&1 || { tail -n 20 $$log; exit 1; }; \
		grep '^\[render\]' $$log; \
	done; log=out/videos/135_06-input-reduced-poses-4.8.log; \
	$(BIN)/python cli.py render --asf $(MOCAP)/135-martialArts.asf --amc $(MOCAP)/135_06-martialArts.amc \
		--reduce poses:0.048 --layout superimposed --frames $(REDUCED_FRAMES) \
		--out out/videos/135_06-input-reduced-poses-4.8.mp4 --no-progress $(VIDEO_ARGS) > $$log 2>&1 \
		|| { tail -n 20 $$log; exit 1; }; grep '^\[render\]' $$log; \
	echo "[videos] $(words $(VIDEO_METHODS) reduced) videos in $$(( $$(date +%s) - start )) s -> out/videos/"

# The analysis report (graphs PNG + SVG, report.md, report.csv) on the four CMU clips, with
# Blender's own F-curves as the baseline, and the key-reduction section (uniform keys, Reduce Keys, Blender's
# Decimate) at REDUCE_BUDGETS, and the Fill Gaps section (GAP_TRIALS seeded gaps per length of GAP_LENGTHS
# frames, Blender's refill as the baseline); on the embedded sample when $(MOCAP) is absent.
REPORT_CLIPS := 07-walk.asf 07_05-walk.amc 09-run.asf 09_06-run.amc 131-dance.asf 131_04-dance.amc \
	135-martialArts.asf 135_06-martialArts.amc
REPORT_ARGS ?=
REDUCE_BUDGETS ?= 0.025 0.048 0.091
GAP_LENGTHS ?= 5 10 20 40 80
GAP_TRIALS ?= 20
report: $(STAMP)
	@if [ -d $(MOCAP) ]; then files="$(addprefix $(MOCAP)/,$(REPORT_CLIPS))"; \
	else echo "[report] $(MOCAP) is absent: the embedded sample only"; files="samples/sample.asf samples/sample.amc"; fi; \
	start=$$(date +%s); $(BIN)/python cli.py report $$files -N 20 --reduce $(REDUCE_BUDGETS) \
		--gaps-bench $(GAP_LENGTHS) --gap-trials $(GAP_TRIALS) --out out/report \
		$(REPORT_ARGS) && \
	echo "[report] $$(( $$(date +%s) - start )) s -> out/report/report.md"

clean:
	rm -rf dist out .pytest_cache .ruff_cache .hypothesis
