# Two commands do everything on a fresh machine (python3, pip, gcc, make):
#   make demo   - set up .venv if missing, then run the course tour (python -m irl_course demo)
#   make test   - set up .venv if missing, then run the whole test suite in quick mode
# TORCH_SPEC pins the CPU wheel that lies on this machine's disk; a looser spec can pull a CUDA build.
PYTHON ?= python3
VENV ?= .venv
TORCH_SPEC ?= torch==2.13.0
PY := $(VENV)/bin/python
STAMP := $(VENV)/.irl_course-installed

.PHONY: setup demo test test-portable pass-rates fuzz exercises check-exercise check-exercise-strict jupyter bench clean \
	book book-quick book-test book-setup pages

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check "$(TORCH_SPEC)"
	$(PY) -m pip install --quiet --disable-pip-version-check -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m irl_course demo

# The whole suite: unit tests, every chapter notebook in quick mode through nbval, exercise meta-tests.
test: $(STAMP)
	IRL_COURSE_QUICK=1 IRL_COURSE_OUTPUTS=$${TMPDIR:-/tmp}/irl_course_test_outputs $(PY) -m pytest tests notebooks --nbval-lax --nbval-current-env -p no:cacheprovider --durations=25

# The learning tests (pytest -m learning) again on other floating-point paths, as another learner's CPU would
# take them: no vector kernels, and AVX2 kernels (where the CPU has AVX2), each on one thread, against
# `make test`'s native kernels (AVX-512 where the CPU has it) on all threads.
# (numpy-only learning tests are left out: torch's kernels and threads cannot change them.)
# The two variants run side by side (make -j2), each writing to its own outputs folder, and each on one thread:
# two torch processes with a thread per core each would contend for the same two cores (OpenMP threads
# spin while they wait), and ran 2.3 times slower that way (25 min each against 11 min on one thread, measured).
# -k runs both even when one fails (make still fails at the end).
# GNU make >= 4 (-O) prints each variant's report in one piece when it ends; make 3.81 (macOS) interleaves them.
OUTPUT_SYNC := $(if $(filter 3.%,$(MAKE_VERSION)),,-O)
LEARNING_TESTS = OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 IRL_COURSE_PORTABLE=1 IRL_COURSE_QUICK=1 IRL_COURSE_OUTPUTS=$${TMPDIR:-/tmp}/irl_course_test_outputs_$@ $(PY) -m pytest tests -m "learning and not numpy_only" -q -p no:cacheprovider
PORTABLE_VARIANTS := portable-generic portable-avx2
.PHONY: $(PORTABLE_VARIANTS)
test-portable: $(STAMP)
	$(MAKE) --no-print-directory -j2 -k $(OUTPUT_SYNC) $(PORTABLE_VARIANTS)
portable-generic: $(STAMP)
	@echo "== learning tests with generic kernels (ATEN_CPU_CAPABILITY=default), one thread"
	ATEN_CPU_CAPABILITY=default $(LEARNING_TESTS)
portable-avx2: $(STAMP)
	@echo "== learning tests with AVX2 kernels (ATEN_CPU_CAPABILITY=avx2), one thread"
	if grep -qw avx2 /proc/cpuinfo 2>/dev/null; then ATEN_CPU_CAPABILITY=avx2 $(LEARNING_TESTS); \
	else echo "this CPU has no AVX2: the avx2 variant is skipped"; fi

# How often each learning test passes over seed offsets and the variants above (slow: see the script's doc).
pass-rates: $(STAMP)
	$(PY) -m benchmarks.learning_pass_rates $(ARGS)

# The readers' property-based tests (Hypothesis) at the long profile: FUZZ examples per test (make test runs 25).
FUZZ ?= 2000
fuzz: $(STAMP)
	IRL_COURSE_FUZZ=$(FUZZ) $(PY) -m pytest tests/test_fuzz_readers.py -q -p no:cacheprovider

# Regenerate the learner notebooks in exercises/ from the solution notebooks.
exercises: $(STAMP)
	$(PY) -m irl_course.exercises build

# Check one exercise notebook: make check-exercise NB=exercises/01_mdps_and_gymnasium.ipynb
check-exercise: $(STAMP)
	$(PY) -m pytest --nbval-lax --nbval-current-env -p no:cacheprovider $(NB)

# Strict check: every cell's output must also match the one saved in the notebook.
check-exercise-strict: $(STAMP)
	$(PY) -m pytest --nbval -p no:cacheprovider $(NB)

# Open the course in Jupyter Lab from the venv (no activation needed).
jupyter: $(STAMP)
	$(VENV)/bin/jupyter lab

bench: $(STAMP)
	$(PY) -m benchmarks

# The website's generated pages (benchmarks, results against SB3, CLI reference) from the records in benchmarks/.
pages: $(STAMP)
	$(PY) -m benchmarks.make_pages

# The course website (Sphinx + myst-nb; needs the [book] extra: make book-setup). `make book` executes every
# chapter at its full budget; executed notebooks are cached per budget under _build/.jupyter_cache, so an
# unchanged chapter is not rerun; the chapters missing from it run side by side, IRL_COURSE_BOOK_JOBS at a time
# (default: the CPU count; book/_ext/parallel_execute.py). `make book-quick` is the same at quick budget (CI).
# Serve the result with `python -m http.server -d _build/html`. `make book-test` checks it in headless Chromium
# (tests/browser).
BOOK_BUILD = env -u MPLBACKEND IRL_COURSE_PROGRESS=0 IRL_COURSE_OUTPUTS=$(CURDIR)/_build/outputs \
	$(PY) -m sphinx -b html -d _build/doctrees --keep-going -q book _build/html
BOOK_STAMP := $(VENV)/.irl_course-book-installed
book-setup: $(BOOK_STAMP)
$(BOOK_STAMP): $(STAMP) pyproject.toml
	$(PY) -m pip install --quiet --disable-pip-version-check -e ".[book]"
	touch $(BOOK_STAMP)

book: book-setup
	IRL_COURSE_QUICK=0 $(BOOK_BUILD)

book-quick: book-setup
	IRL_COURSE_QUICK=1 $(BOOK_BUILD)

book-test: book-setup
	IRL_COURSE_BOOK_TEST=1 $(PY) -m pytest tests/browser -p no:cacheprovider -q

clean:
	rm -rf $(VENV) outputs .pytest_cache _build book/api/generated
