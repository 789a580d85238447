# The two commands of the README: `make demo` and `make test`. Both install what is missing
# (scripts/setup.sh), build with CMake, and are quick when nothing changed.
BUILD ?= build
VENV  := .venv
PY    := $(VENV)/bin/python
RUNNER := $(BUILD)/runner/vkvol-runner

.PHONY: all setup build demo test bench bundle lint format clean

all: build

setup:
	@scripts/setup.sh

$(BUILD)/build.ninja:
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVKVOL_WERROR=ON

build: setup $(BUILD)/build.ninja
	@cmake --build $(BUILD)

# The fireball's [sweep] (technique x steps x jitter) at 256x256, scored against its fp64
# integration; a second run reuses every point and the reference.
demo: build
	$(VENV)/bin/vkvol sweep scenes/fireball.toml --out out/demo \
	  --set image.width=256 --set image.height=256

# The C++ unit tests, then every pytest suite (tests/unit and tests/device).
test: build lint
	ctest --test-dir $(BUILD) --output-on-failure
	$(PY) -m pytest

# Measurements, not tests (bench/RESULTS.md): the sweep tool's ratios, VTK, each technique.
bench: build
	$(VENV)/bin/python -m pip install -q -r bench/requirements.txt
	$(PY) bench/sweeps.py
	$(PY) bench/vtk_compare.py
	$(PY) bench/techniques.py
	$(PY) bench/service.py

# The relocatable bundle, dist/vkvol-bundle-VERSION-linux-x86_64.tar.xz (docs/bundle.md).
bundle: build
	$(PY) scripts/bundle.py --build $(BUILD) --out dist

lint: setup
	$(VENV)/bin/ruff check pipeline service tests bench scripts
	$(VENV)/bin/ruff format --check pipeline service tests bench scripts
	clang-format --dry-run -Werror $$(git ls-files 'runner/*.cpp' 'runner/*.hpp' 'shaders/include/*.h')

format: setup
	$(VENV)/bin/ruff format pipeline service tests bench scripts
	$(VENV)/bin/ruff check --fix pipeline service tests bench scripts
	clang-format -i $$(git ls-files 'runner/*.cpp' 'runner/*.hpp' 'shaders/include/*.h')

clean:
	rm -rf $(BUILD) out dist
