# The comparison harness: sct_harness (text rows in, results out) over the generated
# library, and libsct_shared (the same library as a shared object, for ctypes).
cmake_minimum_required(VERSION 3.13)
project(sct_harness C)

option(SCT_SANITIZE "Build with -fsanitize=address,undefined" OFF)
set(SCT_GENERATED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../generated" CACHE PATH "folder written by sc-teleop generate")

if(SCT_SANITIZE)
  # -g1: the line tables the sanitizers' reports name (after RelWithDebInfo's -g, so it wins;
  # -g's full debug information takes four times as long to compile the batch files)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

set(SCT_STRICT_WARNINGS ON CACHE BOOL "" FORCE)
# The batch entries for this machine's vector unit: the build is for the machine it is made
# on (harness/build.py keys its folder by the CPU too).
set(SCT_BATCH_NATIVE ON CACHE BOOL "" FORCE)
add_subdirectory(${SCT_GENERATED_DIR} generated)

# The one reader of lines and numbers, shared by sct_harness and teleop_loop.
add_library(sct_parse STATIC sct_parse.c)
set_target_properties(sct_parse PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(sct_parse PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_include_directories(sct_parse PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(sct_harness sct_harness.c sct_batch_rows.c)
set_target_properties(sct_harness PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(sct_harness PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(sct_harness PRIVATE sc_teleop sct_parse)

# The same library as one shared object, for ctypes (the simulator's C back end), with the
# operator loop's step (tests call sct_loop_step through it).
add_library(sct_shared SHARED sct_shared.c sct_loop.c)
set_target_properties(sct_shared PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(sct_shared PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(sct_shared PRIVATE "$<LINK_LIBRARY:WHOLE_ARCHIVE,sc_teleop>")

# The operator loop's step (law, RK4, rate limits, angle ranges): teleop_loop's and the
# console's (harness/console, the same source as WebAssembly).
add_library(sct_loop STATIC sct_loop.c)
set_target_properties(sct_loop PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(sct_loop PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_include_directories(sct_loop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sct_loop PUBLIC sc_teleop)

# The fixed-rate teleoperation loop example.
add_executable(teleop_loop teleop_loop.c)
set_target_properties(teleop_loop PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(teleop_loop PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(teleop_loop PRIVATE sct_loop sc_teleop sct_parse)
