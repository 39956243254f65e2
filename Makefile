# mav-igc: every target creates the virtual environment it needs.
# Durations: docs/benchmarks.md, each with its date and the machine's load.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test test-fast bench fmus lint clean cross check-platforms design-check

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found (Python >= 3.11 is needed; set PYTHON=...)"; exit 2; }
	@echo "make: creating $(VENV) and installing mav-igc with its test, design and plot extras"
	@echo "      (once; measured 84-87 s on the shared 2-core VM at load 2-8, 2026-12-16 and -25: numpy, scipy, cvxpy, ...)"
	@t0=$$(date +%s) && \
	echo "  [1/3] $(PYTHON) -m venv $(VENV)" && $(PYTHON) -m venv $(VENV) && \
	echo "  [2/3] upgrading pip" && $(PY) -m pip install --quiet --upgrade pip && \
	echo "  [3/3] pip install -e '.[test,design,plots]' (the longest step; quiet until done)" && \
	$(PY) -m pip install --quiet -e '.[test,design,plots]' && \
	echo "make: $(VENV) ready in $$(( $$(date +%s) - t0 )) s"
	@touch $(STAMP)

# the FMUs are rebuilt only when what goes into them changed (the vendored packages, the
# builders, the registry): `make demo` a second time flies at once; `make -B fmus` forces
FMU_SOURCES := build_fmus.py src/mavigc/__init__.py src/mavigc/registry.py \
	src/mavigc/mission/buildcli.py $(shell find src/mavigc/fmi src/mavigc/components -type f \
	\( -name '*.py' -o -name '*.c' -o -name '*.h' -o -name '*.toml' -o -name '*.json' \) \
	-not -path '*/__pycache__/*' 2>/dev/null)
FMU_STAMP := fmus/.built

$(FMU_STAMP): $(STAMP) $(FMU_SOURCES)
	@echo "make: building the FMUs into fmus/ (their sources changed since the last build)"
	$(PY) build_fmus.py --out fmus
	$(PY) build_fmus.py --native --out fmus/native
	$(PY) build_fmus.py --native --fmi 3 --out fmus/native3
	@touch $(FMU_STAMP)

fmus: $(FMU_STAMP)

# every platform from one command: the native FMUs, FMI 2.0 and 3.0, cross-compiled with
# zig (pip install ziglang, installed here if missing) into fmus/cross/fmi2, fmus/cross/fmi3
cross: $(STAMP)
	@$(PY) -c "import ziglang" 2>/dev/null || { echo "make: installing ziglang (the zig C cross compiler, PyPI)"; $(PY) -m pip install --quiet ziglang; }
	$(PY) build_fmus.py --native --platforms all --out fmus/cross/fmi2
	$(PY) build_fmus.py --native --fmi 3 --platforms all --out fmus/cross/fmi3

# the platform checks (tests/test_platforms.py): glibc <= 2.17, exports, the zig build in
# our master, the aarch64 build under qemu-user and the Windows DLLs under wine flying the
# rectangle (80 s measured, 320 s on busy cores); installs ziglang (PyPI) and, as root, the Debian packages
# qemu-user, wine64, libc6-arm64-cross and llvm; otherwise says in one line what is missing
CHECK_TOOLS := qemu-aarch64 wine llvm-nm llvm-readobj
check-platforms: $(STAMP)
	@$(PY) -c "import ziglang" 2>/dev/null || { echo "make: installing ziglang (the zig C cross compiler, PyPI)"; $(PY) -m pip install --quiet ziglang; }
	@missing=""; for t in $(CHECK_TOOLS); do command -v $$t >/dev/null 2>&1 || missing="$$missing $$t"; done; \
	[ -e /usr/aarch64-linux-gnu/lib/ld-linux-aarch64.so.1 ] || missing="$$missing aarch64-glibc"; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "make: installing qemu-user wine64 libc6-arm64-cross llvm (Debian; missing:$$missing)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq qemu-user wine64 libc6-arm64-cross llvm >/dev/null || exit 2; \
	  else echo "make check-platforms: missing$$missing; install the Debian packages qemu-user wine64 libc6-arm64-cross llvm (as root: apt-get install ...)"; exit 2; fi; \
	fi
	MAV_IGC_PLATFORMS=1 $(PY) -m pytest -q -s tests/test_platforms.py

demo: $(STAMP) $(FMU_STAMP)
	@echo "make: flying the 100 m x 200 m rectangle through the three FMUs -> results/rectangle/"
	$(VENV)/bin/mav-igc run scenarios/rectangle.toml --out results/rectangle

test: $(STAMP)
	@echo "make: every test, in-process and FMU integration; how long it takes, measured with"
	@echo "      the machine's load: docs/benchmarks.md (make test-fast is the edit-run loop)"
	$(PY) -m pytest -q

# the in-process tests without FMU builds, syntheses or calibrations: the edit-run loop
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not integration and not slow"

bench: $(STAMP) $(FMU_STAMP)
	@echo "make: every benchmark (its durations, each with its date and load: docs/benchmarks.md; progress on stderr, the table on stdout)"
	@$(PY) -c "import jsbsim" 2>/dev/null || { echo "make: installing jsbsim (the bench extra: JSBSim's c172x, the peer workload)"; $(PY) -m pip install --quiet jsbsim || echo "make bench: jsbsim cannot be installed here; the JSBSim rows are skipped"; }
	$(PY) -m benchmarks.run

# re-run the designs of the packaged gains and compare bit for bit (issue 21; measured
# 1, 7-11, 0.5 and 8-16 min on 2 busy cores; exit 1 and the differing keys when one does
# not reproduce them)
design-check: $(STAMP)
	$(VENV)/bin/mav-igc design --seed 1 --check
	$(VENV)/bin/mav-igc design --seed 2 --outputs paper --check
	$(VENV)/bin/mav-igc design --method paper --seed 1 --check
	$(VENV)/bin/mav-igc design --method paper-flyable --seed 1 --check

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks build_fmus.py

clean:
	rm -rf $(VENV) results fmus/*.fmu fmus/native fmus/native3 fmus/cross $(FMU_STAMP)
