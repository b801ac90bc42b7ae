# The two commands of the README: `make run` and `make test`.
# Each first installs the system packages the workspace needs (Debian/Ubuntu),
# with sudo when not root, then builds with two jobs (the project's machines
# have two cores).

APT_PACKAGES := libopencv-dev clang libclang-dev pkg-config
SUDO := $(shell [ "$$(id -u)" -eq 0 ] || echo sudo)
CARGO ?= cargo
JOBS ?= 2

.PHONY: run test deps build bench fmt clippy

deps:
	@missing=""; \
	for p in $(APT_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  $(SUDO) apt-get update -q && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -q $$missing; \
	fi
	@rustup component list --installed 2>/dev/null | grep -q clippy || rustup component add clippy rustfmt 2>/dev/null || true

build: deps
	$(CARGO) build --release -j$(JOBS)

# The demo: the simulated Pioneer in the rendered robot lab localises in the
# bundled map, plans a path of places and homes along it; the plot shows the
# map, the path and the driven trajectory.
run: build
	./target/release/cataglyph navigate --map maps/robot-lab.sqlite --goal 3_8 --start 6.3,1.1,45 --plot target/navigate.svg

test: deps
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy -j$(JOBS) --workspace --all-targets -- -D warnings
	$(CARGO) test -j$(JOBS) --workspace

bench: deps
	$(CARGO) bench -j$(JOBS) --workspace

fmt:
	$(CARGO) fmt --all
