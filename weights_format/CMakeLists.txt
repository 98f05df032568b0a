# weights_format/ — .npy/.npz reading and writing, the weights manifest and its validation,
# the deterministic test-weight generator. The contract is SPEC.md.
file(GLOB STACOM_WF_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(stacom_weights_format STATIC ${STACOM_WF_SOURCES})
target_include_directories(stacom_weights_format PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stacom_weights_format PUBLIC stacom_kernels nlohmann_json::nlohmann_json ZLIB::ZLIB)
