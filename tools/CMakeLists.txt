# tools/ — the `stacom` command-line tool (a thin user of the engine) and, in tools/reference/,
# the PyTorch reference scripts (never needed to build or test).
file(GLOB STACOM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(stacom ${STACOM_CLI_SOURCES})
target_link_libraries(stacom PRIVATE stacom_engine CLI11::CLI11)
target_include_directories(stacom PRIVATE ${PROJECT_SOURCE_DIR})

# The demo's weights file, made by the build with the deterministic test-weight generator
# (seeded test weights, not a trained model): `stacom inspect build/demo/test-mlp.npz`.
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/demo/test-mlp.npz
  COMMAND stacom make-test-weights --out ${CMAKE_BINARY_DIR}/demo/test-mlp.npz --seed 1
  DEPENDS stacom COMMENT "Seeded test weights for the demo")
add_custom_target(demo_weights ALL DEPENDS ${CMAKE_BINARY_DIR}/demo/test-mlp.npz)

# The `stacom` Python module (tools/python/, pybind11), when Debian's python3-dev and pybind11-dev are present.
# Not with the sanitizers: an ASan-instrumented module cannot load into an uninstrumented interpreter.
option(STACOM_BUILD_PYTHON "Build the stacom Python module (needs python3-dev, pybind11-dev)" ON)
if(STACOM_BUILD_PYTHON AND NOT STACOM_SANITIZE)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)  # Debian's interpreter (the one with python3-numpy)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG QUIET)
  if(pybind11_FOUND)
    pybind11_add_module(stacom_python python/stacom_module.cpp)
    set_target_properties(stacom_python PROPERTIES OUTPUT_NAME stacom
                          LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
    target_link_libraries(stacom_python PRIVATE stacom_engine)
    target_include_directories(stacom_python PRIVATE ${PROJECT_SOURCE_DIR})
    set(STACOM_PYTHON_MODULE_DIR ${PROJECT_BINARY_DIR}/python PARENT_SCOPE)
    set(STACOM_PYTHON_EXECUTABLE ${Python_EXECUTABLE} PARENT_SCOPE)
    message(STATUS "stacom Python module: ${PROJECT_BINARY_DIR}/python (${Python_EXECUTABLE})")
  else()
    message(STATUS "stacom Python module: not built (needs pybind11-dev and python3-dev)")
  endif()
endif()
