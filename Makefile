# pvdse: the two commands of a fresh machine are `make book` and `make test`.
PYTHON ?= python
JOBS ?= 2
export OPENBLAS_NUM_THREADS = 1
export OMP_NUM_THREADS = 1
export MKL_NUM_THREADS = 1

.PHONY: book book-fast pdf test screenshots bench install

# The pinned environment, then this package (editable: edits take effect without a reinstall).
install:
	$(PYTHON) -m pip install -r environment.txt
	$(PYTHON) -m pip install --no-deps --no-build-isolation -e .

# Execute every chapter (paper settings) and build the HTML book; prints index.html.
book: install
	$(PYTHON) -m pvdse_helpers build --jobs $(JOBS)

# The same with shorter horizons and fewer seeds.
book-fast: install
	$(PYTHON) -m pvdse_helpers build --fast --jobs $(JOBS)

# The book as one PDF too (build/pdf/pvdse.pdf), offline; needs Debian's TeX packages
# (apt-get install latexmk texlive-xetex texlive-latex-extra texlive-fonts-recommended texlive-fonts-extra
#  fonts-freefont-otf lmodern tex-gyre).
pdf: install
	@bash .ci/system-packages tex
	$(PYTHON) -m pvdse_helpers build --pdf --jobs $(JOBS)

# The test suite, including a fast end-to-end build and headless-browser checks. The
# Debian packages those need (Chromium, TeX) are installed first where root can
# (.ci/system-packages); elsewhere the tests that need them skip with the package named.
# The tests run on $(JOBS) workers (pytest-xdist); every test of the one fast build of the
# real book runs on one of them (tests/conftest.py). pytest's exit 5 (no test collected)
# is a failure here.
test: install
	@bash .ci/system-packages browser tex
	@$(PYTHON) -m pytest -n $(JOBS) --dist loadgroup --durations 25; status=$$?; \
	if [ $$status -eq 5 ]; then echo "make test: pytest collected no tests" >&2; exit 1; fi; \
	exit $$status

# Full-page screenshots of every page of the fast build at 1280 and 390 px, for a reader's
# review (build/screenshots/), with the browser checks of the pages.
screenshots: install
	@bash .ci/system-packages browser
	$(PYTHON) -m pytest tests/test_browser.py -k desktop_and_phone --screenshots

# Speed and memory figures, printed (never asserted).
bench: install
	@set -e; for f in benchmarks/bench_*.py; do echo "== $$f"; $(PYTHON) $$f; done
