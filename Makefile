# make run   - build (installing Debian packages when run as root) and start the service
# make test  - build and run every test through ctest
# make container-test - build and run the container image, check the nginx example (as root)
# make fuzz  - build the libFuzzer targets (fuzz preset) and run each for FUZZ_SECONDS (default 60)
# PRESET=debug|asan|release selects the CMake preset (default release).
PRESET ?= release
BUILD := build/$(PRESET)
JOBS ?= 2
PEDONAV := $(BUILD)/server/pedonav
FUZZ_SECONDS ?= 60

.PHONY: deps configure build test run bench container-test fuzz format format-check clean

deps:
	@scripts/install-deps.sh

configure: deps
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build $(BUILD) -j$(JOBS)

test: build tests/openapi/node_modules tests/browser/node_modules
	ctest --test-dir $(BUILD) --output-on-failure -j$(JOBS)

tests/openapi/node_modules: tests/openapi/package-lock.json
	npm ci --prefix tests/openapi --no-audit --no-fund --loglevel=error
	@touch $@

tests/browser/node_modules: tests/browser/package-lock.json
	npm ci --prefix tests/browser --no-audit --no-fund --loglevel=error
	@touch $@

run: build
	$(PEDONAV) serve --web web

bench: build
	$(BUILD)/bench/pipeline_benchmark

container-test: build
	PEDONAV_BINARY=$(PEDONAV) JOBS=$(JOBS) deploy/test-container.sh

fuzz: deps
	@cmake --preset fuzz >/dev/null
	@cmake --build build/fuzz --target fuzzers -j$(JOBS)
	FUZZ_SECONDS=$(FUZZ_SECONDS) scripts/run-fuzzers.sh

format:
	@git ls-files '*.cc' '*.h' | xargs clang-format -i

format-check:
	@git ls-files '*.cc' '*.h' | xargs clang-format --dry-run --Werror

clean:
	rm -rf build
