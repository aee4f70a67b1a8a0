# Builds the featherstar firmware with Debian's avr-g++ and arduino-core-avr (no Arduino IDE),
# and the firmware's frame codec for the host (for the codec tests). Outputs go to build/.
#
#   make            robot firmware build/featherstar.elf (+ .hex)
#   make rig        thrust-rig firmware build/featherstar-rig.elf (+ .hex), HX711 enabled
#   make host       build/host/libfscodec.so and build/host/codec_fuzz (sanitised)
#   make all        all of the above
#   make flash PORT=/dev/ttyACM0    upload build/featherstar.hex with avrdude (Uno bootloader)
#   make limits     regenerate featherstar/fs_limits.h, src/featherstar/device/limits.py and the
#                   limits section of PROTOCOL.md from protocol_limits.toml (every build does)
#
# Debian's arduino-core-avr headers need DECIMAL_DIG with Debian's gcc-avr 5.4.

ARDUINO_DIR ?= /usr/share/arduino/hardware/arduino/avr
CORE_DIR := $(ARDUINO_DIR)/cores/arduino
VARIANT_DIR := $(ARDUINO_DIR)/variants/standard
SKETCH_DIR := featherstar
BUILD := build
MCU := atmega328p
F_CPU := 16000000L

CC := avr-gcc
CXX := avr-g++
OBJCOPY := avr-objcopy
SIZE := avr-size
HOST_CXX ?= g++
PYTHON ?= python3

COMMON := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -DARDUINO=10813 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR \
  -DDECIMAL_DIG=__DECIMAL_DIG__ -Os -g -ffunction-sections -fdata-sections -Wall \
  -I$(CORE_DIR) -I$(VARIANT_DIR) -I$(SKETCH_DIR)
CFLAGS := $(COMMON) -std=gnu11
CXXFLAGS := $(COMMON) -std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics
# --require-defined keeps the build marker (featherstar/build_marker.cpp), which no code reads,
# through --gc-sections, and fails the link if it is missing.
LDFLAGS := -mmcu=$(MCU) -Os -Wl,--gc-sections -Wl,--require-defined=fs_build_marker

CORE_C := $(wildcard $(CORE_DIR)/*.c)
CORE_CPP := $(wildcard $(CORE_DIR)/*.cpp)
CORE_S := $(wildcard $(CORE_DIR)/*.S)
CORE_OBJ := $(patsubst $(CORE_DIR)/%,$(BUILD)/core/%.o,$(CORE_C) $(CORE_CPP) $(CORE_S))

SKETCH_CPP := $(wildcard $(SKETCH_DIR)/*.cpp)
SKETCH_H := $(sort $(wildcard $(SKETCH_DIR)/*.h) $(SKETCH_DIR)/fs_limits.h)

.PHONY: firmware rig host all flash clean limits
firmware: $(BUILD)/featherstar.elf $(BUILD)/featherstar.hex
rig: $(BUILD)/featherstar-rig.elf $(BUILD)/featherstar-rig.hex
host: $(BUILD)/host/libfscodec.so $(BUILD)/host/codec_fuzz
all: firmware rig host
limits: $(SKETCH_DIR)/fs_limits.h

# The numbers shared with the host, from the one table (the generator writes its three outputs,
# each only when it changed; they are committed, so a checkout builds without running it).
LIMITS := $(SKETCH_DIR)/fs_limits.h
$(LIMITS): protocol_limits.toml gen_limits.py
	$(PYTHON) gen_limits.py
	@touch $@

$(BUILD)/core/%.c.o: $(CORE_DIR)/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@
$(BUILD)/core/%.cpp.o: $(CORE_DIR)/%.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) -c $< -o $@
$(BUILD)/core/%.S.o: $(CORE_DIR)/%.S
	@mkdir -p $(dir $@)
	$(CC) $(COMMON) -x assembler-with-cpp -c $< -o $@
$(BUILD)/core.a: $(CORE_OBJ)
	rm -f $@
	avr-ar rcs $@ $^

# One variant directory per build option: robot (RIG=0) and rig (RIG=1).
define sketch_rules
$(BUILD)/$(1)/%.cpp.o: $(SKETCH_DIR)/%.cpp $(SKETCH_H)
	@mkdir -p $$(dir $$@)
	$(CXX) $(CXXFLAGS) -DFEATHERSTAR_RIG=$(2) -c $$< -o $$@
$(BUILD)/$(1)/featherstar.ino.o: $(SKETCH_DIR)/featherstar.ino $(SKETCH_H)
	@mkdir -p $$(dir $$@)
	$(CXX) $(CXXFLAGS) -DFEATHERSTAR_RIG=$(2) -x c++ -include Arduino.h -c $$< -o $$@
$(BUILD)/$(3).elf: $(BUILD)/$(1)/featherstar.ino.o $(patsubst $(SKETCH_DIR)/%,$(BUILD)/$(1)/%.o,$(SKETCH_CPP)) $(BUILD)/core.a
	$(CC) $(LDFLAGS) -o $$@ $$^ -lm
	$(SIZE) $$@
endef
$(eval $(call sketch_rules,robot,0,featherstar))
$(eval $(call sketch_rules,rigobj,1,featherstar-rig))

$(BUILD)/%.hex: $(BUILD)/%.elf
	$(OBJCOPY) -O ihex -R .eeprom $< $@

$(BUILD)/host/libfscodec.so: $(SKETCH_DIR)/fs_codec.cpp $(SKETCH_DIR)/fs_codec.h $(LIMITS)
	@mkdir -p $(dir $@)
	$(HOST_CXX) -O2 -Wall -Wextra -shared -fPIC -I$(SKETCH_DIR) -o $@ $<
$(BUILD)/host/codec_fuzz: ../hil/codec_fuzz.cpp $(SKETCH_DIR)/fs_codec.cpp $(SKETCH_DIR)/fs_codec.h $(LIMITS)
	@mkdir -p $(dir $@)
	$(HOST_CXX) -O1 -g -Wall -Wextra -fsanitize=address,undefined -fno-sanitize-recover=all \
	  -I$(SKETCH_DIR) -o $@ ../hil/codec_fuzz.cpp $(SKETCH_DIR)/fs_codec.cpp

PORT ?= /dev/ttyACM0
flash: $(BUILD)/featherstar.hex
	avrdude -p $(MCU) -c arduino -P $(PORT) -b 115200 -D -U flash:w:$<:i

clean:
	rm -rf $(BUILD)
