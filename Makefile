# wheelflat: the two set-up commands are `make run` and `make test`.
CARGO ?= cargo
BIN := target/release/wheelflat

.PHONY: run test bench python python-bench fig7 fig8 pad-design limits map track-models sleeper-position bogie roughness weld build

build:
	$(CARGO) build --release --locked

# The main job on the bundled default study: Figs. 7 and 8.
run: build
	$(BIN) sweep studies/fig7.json
	$(BIN) sweep studies/fig8.json
	@echo "Parquet and SVG files: results/fig7/ and results/fig8/ (peaks.parquet, peaks.svg, dataset/)"

fig7: build
	$(BIN) sweep studies/fig7.json

fig8: build
	$(BIN) sweep studies/fig8.json

pad-design: build
	$(BIN) sweep studies/pad-design.json

# Speed limits for fresh flats (350 kN): results/speed-limits/limits.parquet and limits.svg.
limits: build
	$(BIN) sweep studies/speed-limits.json

# The peak-force map of speed x fresh flat length: results/flat-map/map.svg.
map: build
	$(BIN) sweep studies/flat-map.json

# The Fig. 7 vehicle curve on each track model: results/track-models/peaks.svg.
track-models: build
	$(BIN) sweep studies/track-models.json

sleeper-position: build
	$(BIN) sweep studies/sleeper-position.json

# The one-wheel vehicle against the bogie (flat leading, trailing): results/bogie/peaks.svg.
bogie: build
	$(BIN) sweep studies/bogie.json

# A flat over rough rails, 50 seeds: results/roughness/statistics.parquet and statistics.svg.
roughness: build
	$(BIN) sweep studies/roughness.json

# P1 and P2 of two dipped welds, 5-40 m/s: results/weld/peaks.parquet (p1_force_n, p2_force_n) and weld.svg.
weld: build
	$(BIN) sweep studies/weld.json

# Installs what the tests need (Python readers, a single-node Slurm), then runs them in release.
test:
	bash .ci/test.sh

# The benchmark: results/bench/bench.json. Its flags go in ARGS, e.g. `make bench ARGS=--quick`
# (a 10 000-point memory sweep instead of 100 000) or `make bench ARGS="--only discrete"`.
ARGS ?=
bench:
	$(CARGO) run --release --locked -p wheelflat-bench -- $(ARGS)

# The Python package in a fresh virtual environment (target/pyvenv), and its tests.
python:
	bash .ci/python-package.sh

# simulate from Python against the engine's own solve; a 10 000-point sweep against the binary.
python-bench: build
	target/pyvenv/bin/python crates/python/bench.py
