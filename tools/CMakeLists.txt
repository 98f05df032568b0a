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
