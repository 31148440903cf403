# taxirl_learner: the learner's logic; main.cc is the thin taxi-learner program.
file(GLOB_RECURSE SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(FILTER SOURCES EXCLUDE REGEX "^${CMAKE_CURRENT_SOURCE_DIR}/main\\.cc$")
if(SOURCES)
  add_library(taxirl_learner STATIC ${SOURCES})
  target_link_libraries(taxirl_learner PUBLIC taxirl_common nlohmann_json::nlohmann_json)
  # The metrics header names the version that wrote it.
  target_compile_definitions(taxirl_learner PRIVATE TAXIRL_VERSION="${PROJECT_VERSION}")
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
  add_executable(taxi-learner main.cc)
  target_link_libraries(taxi-learner PRIVATE taxirl_learner)
endif()

# The dashboard (dashboard.h): cpp-httplib (Debian's build is a shared library whose
# header must see its own defines, hence pkg-config), and its page with Debian's Chart.js
# (libjs-chart.js) built into the binary, as learning_curves.h's pages are.
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib>=0.11)
find_file(TAXIRL_CHART_JS chart.min.js PATHS /usr/share/javascript/chart.js NO_DEFAULT_PATH REQUIRED)
set(TAXIRL_ASSETS_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/learner/dashboard_assets.h)
add_custom_command(
  OUTPUT ${TAXIRL_ASSETS_HEADER}
  COMMAND ${CMAKE_COMMAND}
          "-DASSETS=DashboardPage=${CMAKE_CURRENT_SOURCE_DIR}/presentation/dashboard_page.html\;ChartJs=${TAXIRL_CHART_JS}"
          -DOUTPUT=${TAXIRL_ASSETS_HEADER} -P ${CMAKE_CURRENT_SOURCE_DIR}/presentation/embed_assets.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/presentation/dashboard_page.html ${TAXIRL_CHART_JS}
          ${CMAKE_CURRENT_SOURCE_DIR}/presentation/embed_assets.cmake
  COMMENT "Embedding the dashboard page and Chart.js")
target_sources(taxirl_learner PRIVATE ${TAXIRL_ASSETS_HEADER})
target_include_directories(taxirl_learner PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(taxirl_learner PRIVATE PkgConfig::CPP_HTTPLIB)
