# make run   - build (installing Debian packages when run as root) and start pedonav
# make test  - build and run every test through ctest
# PRESET=debug|asan|release selects the CMake preset (default release).
PRESET ?= release
BUILD := build/$(PRESET)
JOBS ?= 2
PEDONAV := $(BUILD)/server/pedonav

.PHONY: deps configure build test run bench format format-check clean

deps:
	@scripts/install-deps.sh

configure: deps
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build $(BUILD) -j$(JOBS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j$(JOBS)

run: build
	$(PEDONAV) simulate --scenario corridor --out $(BUILD)/corridor
	$(PEDONAV) process --accelerometer $(BUILD)/corridor/accelerometer.csv \
	  --gyroscope $(BUILD)/corridor/gyroscope.csv --preset saleh2012

bench: build
	$(BUILD)/bench/pipeline_benchmark

format:
	@git ls-files '*.cc' '*.h' | xargs clang-format -i

format-check:
	@git ls-files '*.cc' '*.h' | xargs clang-format --dry-run --Werror

clean:
	rm -rf build
