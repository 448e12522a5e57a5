# dempar: `make validate` runs the main job, `make test` the tests.
CARGO ?= cargo
OUT ?= out
DEMPAR := target/release/dempar

.PHONY: build test validate yade specimen-table clean

build:
	$(CARGO) build --release

## The test suite; YADE tests run when YADE is installed (and fail without it if
## DEMPAR_REQUIRE_YADE=1, as in CI).
test:
	$(CARGO) test --workspace

## Make sure YADE is installed (installs Debian's package when run as root).
yade:
	@scripts/ensure-yade.sh

## Every unit case and the 45-sphere lattice, in our engine and in live YADE, compared step by step.
validate: yade build
	$(DEMPAR) validate fixtures/cases/unit fixtures/cases/multibody fixtures/cases/specimen --yade live --out $(OUT)/validate
	@echo "results: $(OUT)/validate (verdict.json, one directory per case)"

## The paper's specimens: sphere counts and coordination numbers beside the paper's.
specimen-table: build
	$(DEMPAR) specimen-table fixtures/cases/paper --out $(OUT)/specimen-table

clean:
	rm -rf $(OUT)
	$(CARGO) clean
