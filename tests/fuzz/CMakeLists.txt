# libFuzzer targets, built only with -DTAXIRL_FUZZ=ON and clang (the `fuzz`
# preset of CMakePresets.json). tests/ci-stages.sh runs each for a bounded time on its seed
# corpus in tests/fuzz/corpus/<name>/.
foreach(name wire_fuzz checkpoint_fuzz config_file_fuzz)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE taxirl_common)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
