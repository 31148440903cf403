# Every tests/<folders>/<name>_test.cc is one test executable, registered with CTest; the
# folders mirror the source tree. Tests that start processes find the programs through
# TAXIRL_BINARY_DIR.
include(GoogleTest)

# One library of test support (fakes and helpers), linked by every test, never by a program.
file(GLOB TAXIRL_TESTING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/testing/*.cc)
add_library(taxirl_testing STATIC ${TAXIRL_TESTING_SOURCES})
target_link_libraries(taxirl_testing PUBLIC taxirl_common GTest::gtest)
target_compile_definitions(taxirl_testing PRIVATE TAXIRL_BINARY_DIR="${CMAKE_BINARY_DIR}")

set(TAXIRL_TEST_LIBRARIES taxirl_testing taxirl_common)
foreach(library taxirl_learner taxirl_worker)
  if(TARGET ${library})
    list(APPEND TAXIRL_TEST_LIBRARIES ${library})
  endif()
endforeach()

file(GLOB_RECURSE TAXIRL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
list(FILTER TAXIRL_TEST_SOURCES EXCLUDE REGEX "^${CMAKE_CURRENT_SOURCE_DIR}/(testing|fuzz)/")
foreach(source ${TAXIRL_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${TAXIRL_TEST_LIBRARIES} nlohmann_json::nlohmann_json
                                        PkgConfig::CPP_HTTPLIB GTest::gtest GTest::gmock
                                        GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    TAXIRL_BINARY_DIR="${CMAKE_BINARY_DIR}" TAXIRL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} PROPERTIES TIMEOUT 300 DISCOVERY_TIMEOUT 60)
endforeach()

# The format stage's function-length count (tests/check-function-length.py), held to
# clang-tidy's numbers for a sample that trips brace counters.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME check_function_length_self_test
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check-function-length.py --self-test)
  set_tests_properties(check_function_length_self_test PROPERTIES TIMEOUT 60)
endif()
