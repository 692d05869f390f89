# UNO Push — two commands do all the set-up on a fresh Debian 12 machine:
#   make demo   install everything, start the lockstep stack, learn, track, plot, stop
#   make test   install everything and run the whole suite (pytest + ctest)
# Every step is idempotent: stamps and dpkg checks make a second run cheap.

PYTHON      ?= python3
VENV        := .venv
PY          := $(VENV)/bin/python
BUILD_DIR   := build
APT_PACKAGES := cmake g++ pkg-config libapriltag-dev libopencv-core-dev libopencv-imgproc-dev \
                libopencv-calib3d-dev pybind11-dev python3-dev nlohmann-json3-dev \
                libegl1 libegl-mesa0 libgl1-mesa-dri
SUDO        := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: all setup apt venv cpp test test-py test-cpp demo lint bench clean

all: setup

setup: apt venv cpp

apt:
	@missing=""; for p in $(APT_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "apt: installing$$missing"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends $$missing; \
	fi

venv: $(VENV)/.stamp

$(VENV)/.stamp: pyproject.toml constraints.txt
	[ -x $(PY) ] || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[dev]'
	touch $@

cpp: venv apt
	@if [ -f perception_cpp/CMakeLists.txt ]; then \
	  cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=$(abspath $(PY)) >/dev/null && \
	  cmake --build $(BUILD_DIR) -j2; \
	fi

test-py: setup
	$(VENV)/bin/pytest -q

test-cpp: setup
	@if [ -f $(BUILD_DIR)/CTestTestfile.cmake ]; then cd $(BUILD_DIR) && ctest --output-on-failure; fi

test: test-cpp test-py

lint: venv
	$(VENV)/bin/ruff check service sim tests

demo: setup
	$(VENV)/bin/unopush demo

clean:
	rm -rf $(BUILD_DIR) runs .pytest_cache
