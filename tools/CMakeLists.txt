# tools/ — the `stacom` command-line tool (a thin user of the engine) and, in tools/reference/,
# the PyTorch reference scripts (never needed to build or test).
file(GLOB STACOM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(stacom ${STACOM_CLI_SOURCES})
target_link_libraries(stacom PRIVATE stacom_engine CLI11::CLI11)
target_include_directories(stacom PRIVATE ${PROJECT_SOURCE_DIR})
