# taxirl_common: what the learner and the worker both use: Taxi World, the tabular model,
# the network and optimiser math, codecs, checkpoint files, config, and the one transport
# seam behind which ZeroMQ lives. The environment and the math never include ZeroMQ.
file(GLOB_RECURSE TAXIRL_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(taxirl_common STATIC ${TAXIRL_COMMON_SOURCES})
target_include_directories(taxirl_common PUBLIC ${TAXIRL_SOURCE_ROOT})
target_link_libraries(taxirl_common PUBLIC
  Eigen3::Eigen spdlog::spdlog CLI11::CLI11 nlohmann_json::nlohmann_json cppzmq Threads::Threads)
if(TARGET taxirl_proto)
  target_link_libraries(taxirl_common PUBLIC taxirl_proto)
endif()
