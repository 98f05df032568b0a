# tests/fuzz/ — fuzzing the input readers. One target per reader, each with its seed corpus in
# corpus/<target>/ (make_corpus.py writes all but corpus/weights):
#   weights     .npy / .npz / manifest.json (fuzz_weights.cpp)
#   obj         geometry::parse_obj                            gltf, glb   geometry::load_mesh (fuzz_mesh.cpp)
#   trajectory  geometry::load_trajectory, .npy and .npz       (fuzz_trajectory.cpp)
#   contacts    pipeline::read_contacts_file (gt_contact.npz)  affordance  pipeline::read_affordance_file (fuzz_object.cpp)
#   body        body::load_body_model (SMPL-X .npz)            (fuzz_body.cpp)
#  * fuzz_replay_<target> (always, any compiler; ctests): the target's seed corpus plus deterministic mutations,
#    through the same entry point as the fuzzer. CI runs them under ASan+UBSan.
#  * fuzz_<target> (with -DSTACOM_BUILD_FUZZERS=ON and clang): libFuzzer binaries whose custom mutator adds the
#    format-aware edits of fuzz_mutate.h to libFuzzer's own; run_fuzzers.sh runs them with a -max_len and a
#    dictionary suited to each format:
#      CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DSTACOM_BUILD_FUZZERS=ON -DSTACOM_SANITIZE=ON
#      cmake --build build-fuzz --target fuzz_gltf -j2
#      tests/fuzz/run_fuzzers.sh build-fuzz 1000000 gltf
# Readers that take a path get their input through a scratch folder (fuzz_support.h; /dev/shm when there is one).
set(STACOM_FUZZ_TARGETS weights obj gltf glb trajectory contacts affordance body)
set(STACOM_FUZZ_ENTRY_SOURCES fuzz_support.cpp fuzz_mesh.cpp fuzz_trajectory.cpp fuzz_object.cpp fuzz_body.cpp)

add_executable(fuzz_replay fuzz_replay.cpp fuzz_mutate.cpp fuzz_weights.cpp ${STACOM_FUZZ_ENTRY_SOURCES})
target_include_directories(fuzz_replay PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(fuzz_replay PRIVATE stacom_engine)
# 1000 mutations of each seed (500 of the weights and body seeds, which cost more): a few seconds per target,
# also under ASan.
foreach(target ${STACOM_FUZZ_TARGETS})
  set(mutations 1000)
  if(target MATCHES "^(weights|body)$")
    set(mutations 500)
  endif()
  add_test(NAME fuzz_replay_${target} COMMAND fuzz_replay ${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target} ${mutations})
  set_tests_properties(fuzz_replay_${target} PROPERTIES TIMEOUT 300)
endforeach()

if(STACOM_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(WARNING "STACOM_BUILD_FUZZERS needs clang (libFuzzer); the fuzz_* targets are not built with ${CMAKE_CXX_COMPILER_ID}")
  else()
    set(STACOM_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
    set(STACOM_FUZZ_LINK_FLAGS -fsanitize=fuzzer,address,undefined)
    file(GLOB STACOM_FUZZ_WF_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/weights_format/*.cpp)
    # The readers (and tinygltf, from its header) are compiled once with the instrumentation into an object
    # library; the rest of the engine comes uninstrumented from stacom_engine, whose copies of these files the
    # linker then leaves out.
    set(STACOM_FUZZ_READER_SOURCES ${STACOM_FUZZ_WF_SOURCES} ${PROJECT_SOURCE_DIR}/engine/geometry/mesh.cpp
      ${PROJECT_SOURCE_DIR}/engine/geometry/gltf.cpp ${PROJECT_SOURCE_DIR}/engine/geometry/trajectory.cpp
      ${PROJECT_SOURCE_DIR}/engine/body/body_model.cpp ${PROJECT_SOURCE_DIR}/engine/pipeline/object_input.cpp)
    add_library(stacom_fuzz_readers OBJECT ${STACOM_FUZZ_ENTRY_SOURCES} fuzz_weights.cpp fuzz_mutate.cpp
      tinygltf_impl.cpp ${STACOM_FUZZ_READER_SOURCES})
    target_link_libraries(stacom_fuzz_readers PRIVATE stacom_engine)
    target_compile_options(stacom_fuzz_readers PRIVATE ${STACOM_FUZZ_FLAGS})
    foreach(target ${STACOM_FUZZ_TARGETS})
      set(format npz)  # the .npy/.npz targets, weights included, mutate archive members and re-pack them
      if(target MATCHES "^(obj|gltf|glb)$")
        set(format ${target})
      endif()
      add_executable(fuzz_${target} fuzz_main.cpp $<TARGET_OBJECTS:stacom_fuzz_readers>)
      target_compile_definitions(fuzz_${target} PRIVATE STACOM_FUZZ_ENTRY=run_${target}_input STACOM_FUZZ_FORMAT=${format})
      target_compile_options(fuzz_${target} PRIVATE ${STACOM_FUZZ_FLAGS})
      target_link_options(fuzz_${target} PRIVATE ${STACOM_FUZZ_LINK_FLAGS})
      target_link_libraries(fuzz_${target} PRIVATE stacom_engine)
    endforeach()
  endif()
endif()
