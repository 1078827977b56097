# The example C bridge, linked against the frictiond bridge SDK two ways:
#   bridge         the shared library (found at run time through the rpath)
#   bridge-static  the static library (no run-time dependency on the SDK)
# Build the SDK first: cargo build --release -p frictiond-bridge
# Then: make -C examples/c [OUT=dir] [LIBDIR=dir]

ROOT ?= $(abspath ../..)
LIBDIR ?= $(ROOT)/target/release
OUT ?= .
CC ?= cc
CFLAGS ?= -std=c11 -O2 -Wall -Wextra -Werror
CPPFLAGS += -I$(ROOT)/sdk/include -I$(ROOT)/shared/contract/include
# What Rust's standard library needs (cargo rustc ... -- --print native-static-libs).
STATIC_LIBS = -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc

all: $(OUT)/bridge $(OUT)/bridge-static

$(OUT)/bridge: bridge.c $(LIBDIR)/libfrictiond_bridge.so
	$(CC) $(CPPFLAGS) $(CFLAGS) $< -o $@ -L$(LIBDIR) -lfrictiond_bridge -lm -Wl,-rpath,$(abspath $(LIBDIR))

$(OUT)/bridge-static: bridge.c $(LIBDIR)/libfrictiond_bridge.a
	$(CC) $(CPPFLAGS) $(CFLAGS) $< -o $@ $(LIBDIR)/libfrictiond_bridge.a $(STATIC_LIBS)

clean:
	rm -f $(OUT)/bridge $(OUT)/bridge-static

.PHONY: all clean
