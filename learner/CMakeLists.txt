# taxirl_learner: the learner's logic; main.cc is the thin taxi-learner program.
file(GLOB SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(FILTER SOURCES EXCLUDE REGEX ".*/main\\.cc$")
if(SOURCES)
  add_library(taxirl_learner STATIC ${SOURCES})
  target_link_libraries(taxirl_learner PUBLIC taxirl_common)
  # The metrics header names the version that wrote it.
  target_compile_definitions(taxirl_learner PRIVATE TAXIRL_VERSION="${PROJECT_VERSION}")
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
  add_executable(taxi-learner main.cc)
  target_link_libraries(taxi-learner PRIVATE taxirl_learner)
endif()
