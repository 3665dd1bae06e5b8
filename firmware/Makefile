# TRT flight controller firmware (ATmega2560, 16 MHz).
#   make            ELF + HEX + flash/RAM report (build/trt_fc.elf, build/trt_fc.hex)
#   make host       host shared libraries of the core (build/host/libtrt_core{,_fixed}.so)
#   make sim        simavr harness (build/sim/trt_simavr)
#   make hil        HIL harness, UARTs on ptys (build/sim/trt_hil; `trt hil`, firmware/sim/)
#   make linkhost   the MAVLink receive/answer code for the host (build/host/liblink.so, tests)
#   make all-targets / clean
# Options: LQR=fixed|float (AVR control law arithmetic, default fixed), TEST_HOOKS=0|1 (1: the
#          MAV_CMD_USER_1 watchdog-stall hook, for test images only; tests build it in their own
#          B directory), EST=ekf|comp (estimator: the steady-state EKF, the default with
#          LQR=fixed, or the complementary filter, the only one with LQR=float), GAINS_CMD
#          (default `trt lqr --emit-c`), EKF_CMD (default `trt ekf --emit-c`), PYTHON, FW_VERSION.
MCU       ?= atmega2560
F_CPU     ?= 16000000UL
LQR       ?= fixed
EST       ?= $(if $(filter fixed,$(LQR)),ekf,comp)
TEST_HOOKS ?= 0
FW_VERSION ?= 0.3.0
B         ?= build
ROOT      := $(abspath ..)
PYTHON    ?= $(shell test -x $(ROOT)/.venv/bin/python && echo $(ROOT)/.venv/bin/python || echo python3)
GAINS_CMD ?= trt lqr --emit-c
EKF_CMD   ?= trt ekf --emit-c
CONTROL_CFG := $(wildcard $(ROOT)/ros2_ws/src/trt_control/trt_control/config/*.yaml)
# what the header is computed from: the vehicle model and the LQR design code
GAINS_DEPS  := $(wildcard $(ROOT)/ros2_ws/src/trt_sim/trt_sim/config/vehicle.yaml \
                 $(ROOT)/ros2_ws/src/trt_control/trt_control/lqr.py \
                 $(ROOT)/ros2_ws/src/trt_control/trt_control/cli.py)
# and the EKF's steady-state gain: its model (thrust_drag_ekf) and the design (steady_ekf)
EKF_DEPS    := $(GAINS_DEPS) $(wildcard $(ROOT)/ros2_ws/src/trt_control/trt_control/steady_ekf.py \
                 $(ROOT)/ros2_ws/src/trt_control/trt_control/thrust_drag_ekf.py)

CORE_SRC  := $(wildcard src/core/*.c)
APP_SRC   := $(wildcard src/app/*.c) hal/avr/hal_avr.c
HOST_HAL  := hal/host/hal_host.c

AVR_CC    := avr-gcc
AVR_FLAGS := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -Wall -Wextra -ffunction-sections \
             -fdata-sections -Iinclude -Ihal -I$(B) -I$(B)/mavlink -Isrc/app
ifeq ($(LQR),fixed)
AVR_FLAGS += -DTRT_LQR_FIXED
endif
ifeq ($(EST),ekf)
ifneq ($(LQR),fixed)
$(error EST=ekf needs LQR=fixed (the EKF runs on the fixed build's integer attitude))
endif
AVR_FLAGS += -DTRT_EST_EKF
endif
ifeq ($(TEST_HOOKS),1)
AVR_FLAGS += -DTRT_TEST_HOOKS
endif
AVR_LDFLAGS := -Wl,--gc-sections -lm

HOST_CFLAGS := -O2 -std=c11 -Wall -Wextra -fPIC -ffp-contract=off -Iinclude -Ihal -I$(B)

CORE_OBJ := $(patsubst src/core/%.c,$(B)/avr/core_%.o,$(CORE_SRC))
# AVR-only assembly of the core (the host build keeps the C reference)
CORE_ASM := $(wildcard src/core/avr/*.S)
CORE_OBJ += $(patsubst src/core/avr/%.S,$(B)/avr/core_asm_%.o,$(CORE_ASM))
APP_OBJ  := $(patsubst %.c,$(B)/avr/%.o,$(notdir $(APP_SRC)))
MAVLINK_H := $(B)/mavlink/common/mavlink.h

.PHONY: all host sim hil clean size all-targets bench lawcheck linkhost FORCE
all: $(B)/trt_fc.elf $(B)/trt_fc.hex $(B)/fw_config.txt size
all-targets: all host sim hil

$(B) $(B)/avr $(B)/host $(B)/sim:
	@mkdir -p $@

# ---- generated headers -----------------------------------------------------------------------
# `trt lqr --emit-c PATH` (trt_control) is the only source of control-design numbers: without the
# `trt` CLI (source scripts/env.sh after scripts/setup) the build stops; there is no fallback.
$(B)/trt_gains.h: $(CONTROL_CFG) $(GAINS_DEPS) | $(B)
	@command -v $(firstword $(GAINS_CMD)) >/dev/null 2>&1 || { \
	    echo "firmware: '$(firstword $(GAINS_CMD))' not found; the gains header comes from" \
	         "'$(GAINS_CMD)' (run scripts/setup, then: source scripts/env.sh)" >&2; exit 1; }
	@echo "gains: $(GAINS_CMD) $@"
	@$(GAINS_CMD) $@ >/dev/null

# `trt ekf --emit-c PATH`: the EKF's steady-state gain at hover and the model it assumes
$(B)/trt_ekf.h: $(CONTROL_CFG) $(EKF_DEPS) | $(B)
	@command -v $(firstword $(EKF_CMD)) >/dev/null 2>&1 || { \
	    echo "firmware: '$(firstword $(EKF_CMD))' not found; the EKF header comes from" \
	         "'$(EKF_CMD)' (run scripts/setup, then: source scripts/env.sh)" >&2; exit 1; }
	@echo "ekf: $(EKF_CMD) $@"
	@$(EKF_CMD) $@ >/dev/null

MAVLINK_XML = $(shell $(PYTHON) -c "import os, pymavlink; d = os.path.dirname(pymavlink.__file__); \
  c = [os.path.join(d, p, 'common.xml') for p in ('message_definitions/v1.0', 'dialects/v20')]; \
  print(next(p for p in c if os.path.exists(p)))")
$(MAVLINK_H): | $(B)
	@echo "mavgen: C, MAVLink 2 -> $(B)/mavlink"
	@$(PYTHON) -m pymavlink.tools.mavgen --lang=C --wire-protocol=2.0 --output=$(B)/mavlink \
	    $(MAVLINK_XML) >/dev/null

$(B)/fw_config.txt: Makefile | $(B)
	@printf 'LQR=%s\nEST=%s\nTEST_HOOKS=%s\nFW_VERSION=%s\n' $(LQR) $(EST) $(TEST_HOOKS) $(FW_VERSION) > $@

# the build's version for AUTOPILOT_VERSION: FW_VERSION (major.minor.patch, a development
# release) and the first 16 hex digits of the git commit (zeros outside a git checkout), sent as
# PX4 sends them (that number's 8 bytes, little-endian: MAVSDK shows them as the hash); the
# header is rewritten only when it changes, so a make without a new commit rebuilds nothing
GIT_COMMIT = $(shell git -C $(ROOT) rev-parse HEAD 2>/dev/null | cut -c1-16)
VERSION_WORDS = $(subst ., ,$(FW_VERSION))
$(B)/trt_version.h: FORCE | $(B)
	@h='$(GIT_COMMIT)'; h=$${h:-0000000000000000}; \
	{ echo '/* generated by firmware/Makefile: the build version (AUTOPILOT_VERSION) */'; \
	  echo '#define TRT_FW_VERSION_MAJOR $(word 1,$(VERSION_WORDS))'; \
	  echo '#define TRT_FW_VERSION_MINOR $(word 2,$(VERSION_WORDS))'; \
	  echo '#define TRT_FW_VERSION_PATCH $(word 3,$(VERSION_WORDS))'; \
	  echo '#define TRT_FW_VERSION_TYPE 0 /* FIRMWARE_VERSION_TYPE_DEV */'; \
	  echo "#define TRT_GIT_COMMIT \"$$h\""; \
	  echo "#define TRT_GIT_HASH64 0x$${h}ULL"; } > $@.tmp; \
	cmp -s $@.tmp $@ && rm -f $@.tmp || mv $@.tmp $@

# ---- AVR ------------------------------------------------------------------------------------
$(B)/avr/core_%.o: src/core/%.c include/*.h $(B)/trt_gains.h $(B)/trt_ekf.h Makefile | $(B)/avr
	$(AVR_CC) -std=c11 $(AVR_FLAGS) -c $< -o $@
$(B)/avr/core_asm_%.o: src/core/avr/%.S Makefile | $(B)/avr
	$(AVR_CC) $(AVR_FLAGS) -c $< -o $@
$(B)/avr/%.o: src/app/%.c include/*.h hal/*.h src/app/*.h $(B)/trt_gains.h $(B)/trt_ekf.h $(B)/trt_version.h $(MAVLINK_H) Makefile | $(B)/avr
	$(AVR_CC) -std=gnu11 $(AVR_FLAGS) -Wno-address-of-packed-member -c $< -o $@
$(B)/avr/hal_avr.o: hal/avr/hal_avr.c hal/*.h Makefile | $(B)/avr
	$(AVR_CC) -std=gnu11 $(AVR_FLAGS) -c $< -o $@

$(B)/trt_fc.elf: $(CORE_OBJ) $(APP_OBJ)
	$(AVR_CC) -mmcu=$(MCU) $^ $(AVR_LDFLAGS) -o $@
$(B)/trt_fc.hex: $(B)/trt_fc.elf
	avr-objcopy -O ihex -R .eeprom $< $@

size: $(B)/trt_fc.elf
	@avr-size -A $< | awk '/^\.text|^\.data|^\.bss|^\.noinit/ {s[$$1]=$$2} END { \
	  fl = s[".text"] + s[".data"]; ram = s[".data"] + s[".bss"] + s[".noinit"]; \
	  printf "flash: %d / 262144 bytes (%.1f %%)\nRAM:   %d / 8192 bytes (%.1f %%) static\n", \
	  fl, 100.0 * fl / 262144, ram, 100.0 * ram / 8192 }'

# ---- host -----------------------------------------------------------------------------------
host: $(B)/host/libtrt_core.so $(B)/host/libtrt_core_fixed.so $(B)/host/libtrt_core_ekf.so
$(B)/host/libtrt_core.so: $(CORE_SRC) $(HOST_HAL) include/*.h hal/*.h $(B)/trt_gains.h $(B)/trt_ekf.h | $(B)/host
	gcc $(HOST_CFLAGS) -shared $(CORE_SRC) $(HOST_HAL) -lm -o $@
$(B)/host/libtrt_core_fixed.so: $(CORE_SRC) $(HOST_HAL) include/*.h hal/*.h $(B)/trt_gains.h $(B)/trt_ekf.h | $(B)/host
	gcc $(HOST_CFLAGS) -DTRT_LQR_FIXED -shared $(CORE_SRC) $(HOST_HAL) -lm -o $@
$(B)/host/libtrt_core_ekf.so: $(CORE_SRC) $(HOST_HAL) include/*.h hal/*.h $(B)/trt_gains.h $(B)/trt_ekf.h | $(B)/host
	gcc $(HOST_CFLAGS) -DTRT_LQR_FIXED -DTRT_EST_EKF -shared $(CORE_SRC) $(HOST_HAL) -lm -o $@

# ---- simavr harness ---------------------------------------------------------------------------
sim: $(B)/sim/trt_simavr
$(B)/sim/trt_simavr: sim/trt_simavr.c sim/sim_uart.h | $(B)/sim
	gcc -O2 -Wall -Wextra -I/usr/include/simavr $< -lsimavr -lelf -lpthread -lm -o $@

hil: $(B)/sim/trt_hil
$(B)/sim/trt_hil: sim/trt_hil.c sim/sim_uart.h | $(B)/sim
	gcc -O2 -Wall -Wextra -I/usr/include/simavr $< -lsimavr -lelf -lpthread -lm -o $@

# ---- the link code on the host (tests/firmware/test_link_parser.py): link.c with the core and
# the host HAL, whose UARTs are byte queues (hal/host/hal_host.c), pgmspace from hal/host/avr
linkhost: $(B)/host/liblink.so
$(B)/host/liblink.so: src/app/link.c src/app/link.h sim/link_host.c $(CORE_SRC) $(HOST_HAL) \
                      include/*.h hal/*.h $(B)/trt_gains.h $(B)/trt_ekf.h $(B)/trt_version.h $(MAVLINK_H) | $(B)/host
	gcc $(HOST_CFLAGS) -std=gnu11 -DTRT_LQR_FIXED -DF_CPU=$(F_CPU) -Ihal/host -Isrc/app \
	    -I$(B)/mavlink -Wno-address-of-packed-member -Wno-stringop-truncation -shared \
	    src/app/link.c sim/link_host.c $(CORE_SRC) $(HOST_HAL) -lm -o $@

clean:
	rm -rf $(B)

# ---- cycle benchmark of the core stages (simavr, no interrupts) --------------------------------
bench: $(B)/bench.elf
$(B)/bench.elf: bench/bench.c $(CORE_OBJ)
	$(AVR_CC) -std=gnu11 $(AVR_FLAGS) $^ $(AVR_LDFLAGS) -Wl,-u,vfprintf -lprintf_min -o $@

# ---- assembly check: the integer control step on random inputs, AVR vs host C (test_simavr.py)
lawcheck: $(B)/lawcheck.elf $(B)/host/lawcheck
$(B)/lawcheck.elf: bench/lawcheck.c $(CORE_OBJ)
	$(AVR_CC) -std=gnu11 $(AVR_FLAGS) $^ $(AVR_LDFLAGS) -Wl,-u,vfprintf -lprintf_min -o $@
$(B)/host/lawcheck: bench/lawcheck.c $(CORE_SRC) $(HOST_HAL) include/*.h hal/*.h $(B)/trt_gains.h $(B)/trt_ekf.h | $(B)/host
	gcc $(HOST_CFLAGS) -DTRT_LQR_FIXED bench/lawcheck.c $(CORE_SRC) $(HOST_HAL) -lm -o $@
