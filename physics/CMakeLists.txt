# physics/ — ODE set-up (ode_runtime), the CMA-ES (cmaes), worlds (world), humanoids under PD (humanoid), the
# physical check (tracking) and the stability stage's per-frame search (stability_search).
# Knows nothing of engine/ (docs/ARCHITECTURE.md §2): it takes bodies and targets as plain data.
file(GLOB STACOM_PHYSICS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(stacom_physics STATIC ${STACOM_PHYSICS_SOURCES})
target_include_directories(stacom_physics PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stacom_physics PUBLIC PkgConfig::ODE Eigen3::Eigen OpenMP::OpenMP_CXX)
