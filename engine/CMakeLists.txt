# engine/ — body model, geometry, networks, samplers and guidance, the pipeline, metrics.
file(GLOB_RECURSE STACOM_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(stacom_engine STATIC ${STACOM_ENGINE_SOURCES})
target_include_directories(stacom_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stacom_engine PUBLIC stacom_kernels stacom_weights_format stacom_physics
  TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
target_compile_definitions(stacom_engine PUBLIC STACOM_VERSION="${PROJECT_VERSION}")

# The trained default models (models/default, docs/TRAINING.md) are embedded in the library (default_models.cpp).
set(STACOM_DEFAULT_MODEL_FILES velocity.npz contact.npz body_discriminator.npz interaction_discriminator.npz
  motion_features.npz)
set(STACOM_DEFAULT_MODELS_DIR ${PROJECT_SOURCE_DIR}/models/default)
set(STACOM_DEFAULT_MODEL_PATHS "")
foreach(model ${STACOM_DEFAULT_MODEL_FILES})
  if(NOT EXISTS ${STACOM_DEFAULT_MODELS_DIR}/${model})
    message(FATAL_ERROR "models/default/${model} is missing: the default models are part of the source tree")
  endif()
  list(APPEND STACOM_DEFAULT_MODEL_PATHS ${STACOM_DEFAULT_MODELS_DIR}/${model})
endforeach()
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/models/default_models.cpp PROPERTIES
  COMPILE_DEFINITIONS "STACOM_DEFAULT_MODELS_DIR=\"${STACOM_DEFAULT_MODELS_DIR}\""
  OBJECT_DEPENDS "${STACOM_DEFAULT_MODEL_PATHS}")
