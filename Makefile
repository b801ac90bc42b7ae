# The two commands of the README: `make run` and `make test`.
# Each first installs the system packages the workspace needs (Debian/Ubuntu),
# with sudo when not root, then builds with two jobs (the project's machines
# have two cores).

APT_PACKAGES := libopencv-dev clang libclang-dev pkg-config
# Real images the tests read (see crates/testdata): the graffiti and Leuven
# pairs (opencv-doc), the real panoramas (stellarium-data). Without their
# recommends: only the data is wanted, not the programs.
TEST_APT_PACKAGES := opencv-doc stellarium-data
SUDO := $(shell [ "$$(id -u)" -eq 0 ] || echo sudo)
CARGO ?= cargo
JOBS ?= 2

.PHONY: run test deps test-deps build bench fmt clippy check-maps eval-navigation eval-homing eval-catchment eval-compass eval-record docs-log

# $(call apt-install,PACKAGES,EXTRA_FLAGS): installs those not installed yet.
define apt-install
	@missing=""; \
	for p in $(1); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  $(SUDO) apt-get update -q && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -q $(2) $$missing; \
	fi
endef

deps:
	$(call apt-install,$(APT_PACKAGES),)
	@rustup component list --installed 2>/dev/null | grep -q clippy || rustup component add clippy rustfmt 2>/dev/null || true

build: deps
	$(CARGO) build --release -j$(JOBS)

# The demo: the simulated Pioneer in the rendered robot lab localises in the
# bundled map, plans a path of places and homes along it; the plot shows the
# map, the path and the driven trajectory.
run: build
	./target/release/cataglyph navigate --map maps/robot-lab.sqlite --goal 3_8 --start 6.3,1.1,45 --plot target/navigate.svg

test-deps: deps
	$(call apt-install,$(TEST_APT_PACKAGES),--no-install-recommends)

test: test-deps
	$(CARGO) fmt --all -- --check
	scripts/check-light-crates.sh
	$(CARGO) clippy -j$(JOBS) --workspace --all-targets -- -D warnings
	$(CARGO) test -j$(JOBS) --workspace

# Both bundled maps rebuilt from fresh renders in a scratch folder, checked
# byte for byte against the committed ones.
check-maps: build
	scripts/rebuild-maps.sh

# The long measurements of docs/evaluation.md, ignored by `make test`: every
# homing signal on ten navigations in each of three worlds (about 45 minutes
# a world on two cores), twenty navigations on each bundled map with and
# without the sonar (and in the changed office with it), twenty in each of
# issue 17's rooms and their changed variants (about 35 minutes), the
# changed box yard on linear and on local grey levels (20 minutes), and the
# return ratio of every place of the bundled maps (hours). Each test asserts
# the issue's targets, or the figures docs/evaluation.md reports where they
# are not met yet.
eval-navigation: test-deps
	$(CARGO) test -j$(JOBS) --release --test navigation -- --ignored --nocapture --test-threads 1

# Every heading source against the truth on 200 rendered queries (issue 15).
eval-compass: test-deps
	$(CARGO) test -j$(JOBS) --release --test cli_compass -- --ignored --nocapture --test-threads 1

# Maps the robot records itself (issue 16): the lab's route recorded by the
# simulated robot and through the P2OS driver with the PTU sweep, each map
# navigated between its places (about 20 minutes).
# The figures of docs/robot.md's "Watching a run" (a logged run of make run's).
docs-log: build
	scripts/log-figures.sh

eval-record: test-deps
	$(CARGO) test -j$(JOBS) --release --test recorded_maps -- --ignored --nocapture --test-threads 1

# Table 4 of the stable ALV against the paper's ALV in the paper's three
# rooms (issue 14).
eval-homing: test-deps
	$(CARGO) test -j$(JOBS) --release --test cli_features -- --ignored --nocapture --test-threads 1

eval-catchment: test-deps
	$(CARGO) test -j$(JOBS) --release --test cli_catchment -- --ignored --nocapture --test-threads 1

bench: test-deps
	$(CARGO) bench -j$(JOBS) --workspace

fmt:
	$(CARGO) fmt --all
