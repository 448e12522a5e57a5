# dempar: `make validate` runs the main job, `make test` the tests.
CARGO ?= cargo
OUT ?= out
DEMPAR := target/release/dempar

.PHONY: build test validate yade specimen-table small sweep hard-cases bench bench-sizes paper paper-references report-shot case-fields clean

build:
	$(CARGO) build --release

## The test suite; YADE tests run when YADE is installed (and fail without it if
## DEMPAR_REQUIRE_YADE=1, as in CI). It ends with the list of tests that skipped, and why.
## One test thread more than the cores: many tests wait (on Slurm's queue, a YADE timeout, a
## held job), and the extra thread keeps the cores busy meanwhile.
TEST_THREADS ?= $(shell echo $$(( $$(nproc) + 1 )))
test:
	@rm -f target/skipped-tests.txt
	@DEMPAR_SKIP_LOG=$(CURDIR)/target/skipped-tests.txt $(CARGO) test --workspace -- --test-threads $(TEST_THREADS); status=$$?; \
	if [ -s target/skipped-tests.txt ]; then echo "Skipped tests (and why):"; cat target/skipped-tests.txt; \
	else echo "No test was skipped."; fi; exit $$status
# The benches are not built by `cargo test`; a changed engine API must not leave them broken.
# (Built in the test profile, whose dependencies the tests just built: a `cargo check` would
# check every dependency again, about 30 s.)
	$(CARGO) test --workspace --benches --no-run
# The API docs build with no broken link.
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --no-deps --workspace
# The code is as `cargo fmt` writes it (rustfmt.toml), so that a change's diff is its own.
	$(CARGO) fmt --all -- --check

## Make sure YADE is installed (installs Debian's package when run as root).
yade:
	@scripts/ensure-yade.sh

## Every unit case and the 45-sphere lattice, in our engine and in live YADE, compared step by step;
## the small loading cases judged by their metrics; and the speed-against-error sweep in the report.
validate: yade build sweep
	$(DEMPAR) validate fixtures/cases/unit fixtures/cases/closed-form fixtures/cases/multibody fixtures/cases/specimen fixtures/cases/small --yade live --sweep $(OUT)/sweep --out $(OUT)/validate
	@echo "results: $(OUT)/validate (verdict.json, report.html, one directory per case)"

## The paper's specimens: sphere counts and coordination numbers beside the paper's.
specimen-table: build
	$(DEMPAR) specimen-table fixtures/cases/paper --out $(OUT)/specimen-table

## The paper's loading tests (fixtures/cases/paper): our engine on every case, YADE from its
## recorded references (fixtures/reference/paper; a case never recorded gets no YADE row, and
## is named: live, the d_min 0.125 mm pair would be a day of YADE each, which
## `make paper-references` is for); out/paper/paper.json and report.html.
paper: build
	$(DEMPAR) paper fixtures/cases/paper --yade recorded --out $(OUT)/paper

## The paper's YADE references, made through the matrix on Slurm (scripts/local-slurm.sh start
## for a one-node cluster here; hours of YADE), then recorded from it.
paper-references: yade build
	$(DEMPAR) matrix fixtures/cases/paper --engines yade --backend slurm --wait --out $(OUT)/paper-references
	$(DEMPAR) refresh-references --from-matrix $(OUT)/paper-references --references fixtures/reference/paper

## The small loading tests in both engines (each past its peak in about a minute of YADE time).
small: yade build
	for c in compression-2d tension-2d compression-2d-itz; do \
	  $(DEMPAR) run fixtures/cases/small/$$c.json --engine rust --out $(OUT)/small/$$c/rust && \
	  $(DEMPAR) run fixtures/cases/small/$$c.json --engine yade --out $(OUT)/small/$$c/yade || exit 1; \
	done

## Speed against error: the small compression case at nine time steps in both engines, each against
## YADE at the finest (dt_factor 0.1); sweep.json, sweep.csv and the Pareto plot pareto.svg.
## Its 19 runs two at a time on this 2-core machine, each on a core of its own: the same figures,
## wall times 0-12% longer than one at a time (docs/speed.md); SWEEP_JOBS=1 for one at a time.
SWEEP_PARAM ?= dt_factor=0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9
SWEEP_ENGINES ?= rust,yade
SWEEP_JOBS ?= $(shell nproc)
sweep: yade build
	$(DEMPAR) sweep fixtures/cases/small/compression-2d.json --param $(SWEEP_PARAM) --engines $(SWEEP_ENGINES) --jobs $(SWEEP_JOBS) --out $(OUT)/sweep

## The hard cases (fixtures/cases/hard) in both engines: stable or not, energy balance, agreement.
hard-cases: yade build
	$(DEMPAR) hard-cases --out $(OUT)/hard-cases

## The speed table of docs/speed.md: both bench cases, one and two threads, ours against YADE -j1/-j2.
bench: yade build
	$(DEMPAR) bench fixtures/cases/bench/compression-2d-p95.json --steps 2000 --threads 1 --savings --repeat 3 --out $(OUT)/bench/2d-t1
	$(DEMPAR) bench fixtures/cases/bench/compression-2d-p95.json --steps 2000 --threads 2 --out $(OUT)/bench/2d-t2
	$(DEMPAR) bench fixtures/cases/bench/compression-3d.json --steps 300 --threads 1 --repeat 3 --out $(OUT)/bench/3d-t1
	$(DEMPAR) bench fixtures/cases/bench/compression-3d.json --steps 300 --threads 2 --out $(OUT)/bench/3d-t2

## The size series of docs/speed.md: one grading at several sizes, the cost per contact-step in
## both engines (2D: about 2k, 8k and 30k spheres; 3D: 25k and 100k), one thread; out/bench-sizes.
SIZES_2D := fixtures/cases/bench/size/2d-2k.json fixtures/cases/bench/size/2d-8k.json fixtures/cases/bench/size/2d-30k.json
SIZES_3D := fixtures/cases/bench/size/3d-25k.json fixtures/cases/bench/size/3d-100k.json
bench-sizes: yade build
	$(DEMPAR) bench-series $(SIZES_2D) --steps 1000 --out $(OUT)/bench-sizes/2d
	$(DEMPAR) bench-series $(SIZES_3D) --steps 100 --out $(OUT)/bench-sizes/3d

## Render the recorded-mode report in headless Chromium and save a screenshot to look at.
report-shot: build
	$(DEMPAR) validate fixtures/cases/small fixtures/cases/unit --yade recorded --out $(OUT)/report
	command -v chromium >/dev/null || apt-get install -y chromium
	chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
	  --disable-background-networking --disable-component-update --disable-sync \
	  --user-data-dir=$$(mktemp -d) --window-size=1400,2400 \
	  --screenshot=$(OUT)/report.png file://$$(pwd)/$(OUT)/report/report.html
	@echo "screenshot: $(OUT)/report.png"

## The case-field table, after a schema change: docs/case-fields.md.
case-fields: build
	$(DEMPAR) case-fields > docs/case-fields.md

clean:
	rm -rf $(OUT)
	$(CARGO) clean
