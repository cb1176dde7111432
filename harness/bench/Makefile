# Builds the benchmark programs of `sc-teleop bench` (codegen/bench.py drives it; see
# its docstring). One build folder per flag set:
#
#   make -C harness/bench BUILD=/abs/dir OPT='-O2 -march=native' GEN=/abs/generated \
#        PIN_PREFIX=/abs/cmeel.prefix [EIGEN_INC=/usr/include/eigen3] [targets]
#
#   $(BUILD)/lib/libsc_teleop.a   the generated library (double), built by generated/Makefile with
#                                 -fPIC and hidden symbols: one set of objects for every program
#                                 below (on a default-PIE toolchain such as Debian's gcc they are
#                                 the same instructions as without those flags)
#   $(BUILD)/sct_bench            times every generated function (sct_bench.c)
#   $(BUILD)/libsct_percall.so    sct_d_sc_nullspace per call, timed from Python in the bench's own
#                                 process (percall.c), over the same library
#   $(BUILD)/sct_pin_bench        Pinocchio + Eigen sc_nullspace (pin_baseline.cpp), header-only:
#                                 Pinocchio's templates are compiled here with $(OPT). (The `pin`
#                                 wheel's precompiled instantiations, PINOCCHIO_ENABLE_TEMPLATE_
#                                 INSTANTIATION + libpinocchio_default, are not used: with
#                                 -march=native the program crashes in free(), Eigen's alignment
#                                 ABI differing from the wheel's, and at -O2 it was slower.)
#                                 Needs about 2.3 GB of memory and a minute to compile.
CC ?= cc
CXX ?= c++
OPT ?= -O2
BUILD ?= build
GEN ?= ../../generated
EIGEN_INC ?= /usr/include/eigen3
PIN_PREFIX ?=

# pinocchio::pinocchio_headers' INTERFACE_COMPILE_DEFINITIONS (lib/cmake/pinocchio)
PIN_DEFS = -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12
PIN_CXXFLAGS = -std=c++17 $(OPT) -DNDEBUG -w -I. -I$(GEN) -isystem $(EIGEN_INC) \
    -isystem $(PIN_PREFIX)/include $(PIN_DEFS)
LIB = $(BUILD)/lib/libsc_teleop.a

all: $(BUILD)/sct_bench $(BUILD)/sct_pin_bench $(BUILD)/libsct_percall.so

# Re-archived on every run: an archive updated in place would keep the objects of
# functions that a regeneration removed.
lib:
	@mkdir -p $(BUILD)/lib
	rm -f $(LIB)
	$(MAKE) -C $(GEN) OBJDIR=$(abspath $(BUILD))/lib PRECISION=double CC='$(CC)' CFLAGS='$(OPT) -fPIC -fvisibility=hidden'

$(BUILD)/sct_bench: sct_bench.c bench_common.h lib
	$(CC) -std=c99 $(OPT) -Wall -Wextra -Werror -I. -I$(GEN) sct_bench.c $(LIB) -lm -o $@

$(BUILD)/libsct_percall.so: percall.c ours_sc_nullspace.c bench_common.h lib
	$(CC) -std=c99 $(OPT) -fPIC -fvisibility=hidden -shared -Wall -Wextra -Werror -I. -I$(GEN) percall.c ours_sc_nullspace.c \
	    $(LIB) -lm -o $@

# does not depend on the generated code: regenerating does not recompile it, and the builds of
# several models with the same flags can share it (PIN_OBJ)
PIN_OBJ ?= $(BUILD)/pin_baseline.o
$(PIN_OBJ): pin_baseline.cpp bench_common.h
	@mkdir -p $(dir $(PIN_OBJ))
	$(CXX) $(PIN_CXXFLAGS) -c pin_baseline.cpp -o $@

$(BUILD)/ours_sc_nullspace.o: ours_sc_nullspace.c lib
	$(CC) -std=c99 $(OPT) -Wall -Wextra -Werror -I$(GEN) -c ours_sc_nullspace.c -o $@

$(BUILD)/sct_pin_bench: $(PIN_OBJ) $(BUILD)/ours_sc_nullspace.o lib
	$(CXX) $(PIN_OBJ) $(BUILD)/ours_sc_nullspace.o $(LIB) -lm -o $@

.PHONY: all lib
