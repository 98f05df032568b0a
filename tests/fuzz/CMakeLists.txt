# tests/fuzz/ — fuzzing the weights readers (.npy, .npz, manifest.json).
#  * fuzz_replay (always, any compiler; a ctest): the seed corpus in corpus/ plus deterministic
#    mutations of every file, through the same entry point as the fuzzer. CI runs it under ASan+UBSan.
#  * fuzz_weights (with -DSTACOM_BUILD_FUZZERS=ON and clang): a libFuzzer binary, e.g.
#      CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DSTACOM_BUILD_FUZZERS=ON
#      cmake --build build-fuzz --target fuzz_weights -j2
#      build-fuzz/tests/fuzz/fuzz_weights -max_total_time=300 -rss_limit_mb=2048 NEW_CORPUS_DIR tests/fuzz/corpus
add_executable(fuzz_replay fuzz_replay.cpp fuzz_weights.cpp)
target_include_directories(fuzz_replay PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(fuzz_replay PRIVATE stacom_weights_format)
add_test(NAME fuzz_replay COMMAND fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus 500)
set_tests_properties(fuzz_replay PROPERTIES TIMEOUT 300)

if(STACOM_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(WARNING "STACOM_BUILD_FUZZERS needs clang (libFuzzer); fuzz_weights is not built with ${CMAKE_CXX_COMPILER_ID}")
  else()
    # The weights_format sources are compiled into the fuzzer itself so that they carry libFuzzer's
    # coverage instrumentation (the static library is built without it).
    file(GLOB STACOM_FUZZ_WF_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/weights_format/*.cpp)
    add_executable(fuzz_weights fuzz_weights.cpp ${STACOM_FUZZ_WF_SOURCES})
    target_include_directories(fuzz_weights PRIVATE ${PROJECT_SOURCE_DIR})
    target_compile_definitions(fuzz_weights PRIVATE STACOM_LIBFUZZER)
    target_compile_options(fuzz_weights PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
    target_link_options(fuzz_weights PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(fuzz_weights PRIVATE stacom_kernels nlohmann_json::nlohmann_json ZLIB::ZLIB)
  endif()
endif()
