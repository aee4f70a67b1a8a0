# Builds the simavr hardware-in-the-loop harness (build/featherstar-hil) on libsimavr (the harness
# pumps its pty itself; simavr's uart_pty part wedged). Debian packages: simavr libsimavr-dev libelf-dev.
CC ?= gcc
BUILD := build
SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
LIBDIR := $(shell pkg-config --variable=libdir simavr 2>/dev/null || echo /usr/lib/x86_64-linux-gnu)

.PHONY: all clean
all: $(BUILD)/featherstar-hil

$(BUILD)/featherstar-hil: harness.c
	@mkdir -p $(BUILD)
	$(CC) -O2 -Wall -Wextra $(SIMAVR_CFLAGS) -o $@ harness.c -L$(LIBDIR) -lsimavr -lelf -lpthread -lutil

clean:
	rm -rf $(BUILD)
