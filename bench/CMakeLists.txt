# Every bench/<name>_bench.cc is one Google Benchmark program. bench/RESULTS.md records
# their numbers with the command that made them.
set(TAXIRL_BENCH_LIBRARIES taxirl_common)
foreach(library taxirl_learner taxirl_worker)
  if(TARGET ${library})
    list(APPEND TAXIRL_BENCH_LIBRARIES ${library})
  endif()
endforeach()

file(GLOB TAXIRL_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(source ${TAXIRL_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${TAXIRL_BENCH_LIBRARIES} benchmark::benchmark)
endforeach()

# The service benchmarks: plain programs (their own main), driven by the scripts
# beside them (bench/service_bench.py) and smoke-tested by CTest.
add_executable(learner_load learner_load.cc)
target_link_libraries(learner_load PRIVATE ${TAXIRL_BENCH_LIBRARIES})
target_include_directories(learner_load PRIVATE ${TAXIRL_SOURCE_ROOT})
add_executable(latency_relay latency_relay.cc)
target_link_libraries(latency_relay PRIVATE CLI11::CLI11)

# Smoke test of the instruments above: they run and write well-formed JSON (no timing).
if(TAXIRL_BUILD_TESTS AND TARGET taxi-learner)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME bench_instruments_smoke
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/smoke_test.py
                   --build ${CMAKE_BINARY_DIR})
  set_tests_properties(bench_instruments_smoke PROPERTIES TIMEOUT 60)
endif()
