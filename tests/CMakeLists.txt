# tests/ — doctest suites, one executable per subfolder (tests/<area>/*.cpp → test_<area>),
# registered with ctest. Fixtures from the PyTorch reference live in tests/fixtures/.
set(STACOM_FIXTURES_DIR ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)

add_library(stacom_test_main STATIC doctest_main.cpp test_support.cpp)
target_include_directories(stacom_test_main PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stacom_test_main PUBLIC doctest::doctest stacom_engine)
target_compile_definitions(stacom_test_main PUBLIC
  STACOM_FIXTURES_DIR="${STACOM_FIXTURES_DIR}"
  STACOM_SHARED_DATA_DIR="${STACOM_SHARED_DATA_DIR}"
  STACOM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  STACOM_BINARY_DIR="${PROJECT_BINARY_DIR}")

file(GLOB STACOM_TEST_AREAS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(area_dir ${STACOM_TEST_AREAS})
  get_filename_component(area ${area_dir} NAME)
  if(NOT IS_DIRECTORY ${area_dir} OR area STREQUAL "fixtures" OR area STREQUAL "fuzz")
    continue()
  endif()
  file(GLOB area_sources CONFIGURE_DEPENDS ${area_dir}/*.cpp)
  if(NOT area_sources)
    continue()
  endif()
  add_executable(test_${area} ${area_sources})
  target_link_libraries(test_${area} PRIVATE stacom_test_main)
  add_test(NAME ${area} COMMAND test_${area})
  set_tests_properties(${area} PROPERTIES TIMEOUT 900)
endforeach()

# Per-area extras (fuzz replay, end-to-end CLI runs) add themselves here.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()

# End-to-end runs of `stacom generate`: test_cli runs the built binary, test_pipeline and
# test_cli validate scene.glb with the glTF validator harness of tests/output.
foreach(area pipeline cli)
  if(TARGET test_${area})
    target_sources(test_${area} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/output/gltf_validator.cpp)
  endif()
endforeach()
if(TARGET test_cli)
  target_sources(test_cli PRIVATE ${PROJECT_SOURCE_DIR}/tools/cli/progress.cpp)  # the progress reporter's unit test
endif()
if(TARGET test_cli AND TARGET stacom)
  add_dependencies(test_cli stacom)  # the tests run ${PROJECT_BINARY_DIR}/tools/stacom (tests/cli_support.h)
endif()

# The Python module's suite (tools/python), with Debian's interpreter, when the module is built.
if(TARGET stacom_python)
  add_test(NAME python COMMAND ${STACOM_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/test_stacom.py)
  set_tests_properties(python PROPERTIES TIMEOUT 600 ENVIRONMENT
    "PYTHONPATH=${STACOM_PYTHON_MODULE_DIR};STACOM_TEST_BIN=${PROJECT_BINARY_DIR}/tools/stacom;STACOM_TEST_TMP=${PROJECT_BINARY_DIR}/python-test-tmp")
  file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/python-test-tmp)
endif()
