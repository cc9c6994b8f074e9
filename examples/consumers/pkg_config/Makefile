# Consumer of an installed flexjoint through pkg-config:
#   PKG_CONFIG_PATH=<prefix>/lib/pkgconfig make
CC ?= cc
CXX ?= c++
PKG_CONFIG ?= pkg-config

all: consumer_c consumer_cpp

consumer_c: ../consumer.c
	$(CC) -std=c99 -Wall -Wextra -o $@ $< $$($(PKG_CONFIG) --cflags --libs flexjoint) -lm \
	  -Wl,-rpath,$$($(PKG_CONFIG) --variable=libdir flexjoint)

consumer_cpp: ../consumer.cpp
	$(CXX) -std=c++17 -Wall -Wextra -o $@ $< $$($(PKG_CONFIG) --cflags flexjoint-core)

clean:
	rm -f consumer_c consumer_cpp
.PHONY: all clean
