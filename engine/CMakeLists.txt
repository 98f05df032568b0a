# engine/ — body model, geometry, networks, samplers and guidance, the pipeline, metrics.
file(GLOB_RECURSE STACOM_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(stacom_engine STATIC ${STACOM_ENGINE_SOURCES})
target_include_directories(stacom_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stacom_engine PUBLIC stacom_kernels stacom_weights_format stacom_physics
  TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
target_compile_definitions(stacom_engine PUBLIC STACOM_VERSION="${PROJECT_VERSION}")
