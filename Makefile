# The two commands of the README's quick start, and what they stand on.
# `make run`  — replay the shipped take through the pipeline and show what it did.
# `make test` — the whole test suite (what CI runs).

CARGO ?= cargo

.PHONY: run test setup build bench fixtures

setup:
	bash scripts/setup

build: setup
	$(CARGO) build --release

run: build
	./target/release/vfad --backend replay --input fixtures/takes/default.mcap

test: setup
	$(CARGO) test --workspace

bench:
	$(CARGO) bench --workspace

fixtures:
	bash scripts/make-default-take
