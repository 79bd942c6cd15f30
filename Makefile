# ARDOP stack: the two commands a new user runs are `make demo` and `make test`.
# Everything builds out of tree into $(BUILD_DIR) through CMake + Ninja.
BUILD_DIR ?= build
BUILD_TYPE ?= RelWithDebInfo
CTEST_ARGS ?=
JOBS ?= $(shell nproc)
LOG ?=

.PHONY: all build deps configure test demo spy logplayer-gui bench format flash clean install package

all: build

deps:
	@bash tools/deps.sh

$(BUILD_DIR)/build.ninja:
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=$(BUILD_TYPE)

configure: $(BUILD_DIR)/build.ninja

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

# deps + build + every test, ending with CTest's summary line.
test: deps
	@$(MAKE) --no-print-directory build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

# deps + build + the showcase task on the simulated robot, recorded into logs/.
demo: deps
	@$(MAKE) --no-print-directory build
	bash tools/demo.sh $(BUILD_DIR)

# lcm-spy with the message catalogue's jar on its class path.
spy: deps
	@$(MAKE) --no-print-directory build
	bash tools/lcm-java.sh $(BUILD_DIR) spy

logplayer-gui: deps
	@$(MAKE) --no-print-directory build
	bash tools/lcm-java.sh $(BUILD_DIR) logplayer $(LOG)

bench: deps
	@$(MAKE) --no-print-directory build
	bash tools/bench.sh $(BUILD_DIR)

format:
	find controller services vision sim_ode firmware tools tests \
	  \( -name '*.cpp' -o -name '*.hpp' -o -name '*.c' -o -name '*.h' \) -print0 | xargs -0 -r clang-format -i

flash: build
	bash firmware/flash.sh $(BUILD_DIR)

# Installs under PREFIX (default /usr/local), staged under DESTDIR if set.
PREFIX ?= /usr/local
install: configure
	cmake -S . -B $(BUILD_DIR) -DCMAKE_INSTALL_PREFIX=$(PREFIX)
	cmake --build $(BUILD_DIR) -j $(JOBS)
	DESTDIR=$(DESTDIR) cmake --install $(BUILD_DIR)

# A .deb of the whole stack (prefix /usr) in $(BUILD_DIR)/package/.
package: build
	cd $(BUILD_DIR) && cpack -G DEB

clean:
	rm -rf $(BUILD_DIR)
