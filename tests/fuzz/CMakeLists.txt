# libFuzzer harness for the scene loader; not part of the default build. Configure with clang:
#   cmake -S . -B build-fuzz -DCHUTE_FUZZ=ON -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++
#   cmake --build build-fuzz --target scene_loader_fuzz
# or simply run scripts/tools/fuzz.sh [SECONDS]. Needs Debian's clang and libclang-rt-14-dev.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CHUTE_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()

set(CHUTE_FUZZ_SANITIZERS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer)

# scene_loader.cpp is compiled again here, instrumented; yaml-cpp comes from Debian as is.
add_executable(scene_loader_fuzz scene_loader_fuzz.cpp ${PROJECT_SOURCE_DIR}/src/scene/scene_loader.cpp)
target_include_directories(scene_loader_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_options(scene_loader_fuzz PRIVATE -g -O1 ${CHUTE_FUZZ_SANITIZERS})
target_link_options(scene_loader_fuzz PRIVATE ${CHUTE_FUZZ_SANITIZERS})
target_link_libraries(scene_loader_fuzz PRIVATE yaml-cpp)
