# The Python module `taxirl` (python/taxirl, the engine in _taxirl built here with pybind11).
# The package is assembled in ${CMAKE_BINARY_DIR}/python/taxirl; import it with
#   PYTHONPATH=build/python /usr/bin/python3 -c "import taxirl"
#
# Debian's system Python (/usr/bin/python3, with python3-dev and python3-numpy) is the one
# found by default, not a python3 that comes first on PATH (pyenv): the extension only
# loads in the interpreter whose headers it was built with. Override with -DPython_EXECUTABLE.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the taxirl module is built for")
endif()
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

# The engine, compiled again as position-independent code for the shared module: the
# game, the model, the solvers and the exact scorer. Not taxirl_common/taxirl_learner
# themselves, which stay non-PIC for the programs' speed and would bring ZeroMQ, protobuf
# and spdlog into the module.
add_library(taxirl_engine_pic STATIC
  ${TAXIRL_SOURCE_ROOT}/common/base/format.cc
  ${TAXIRL_SOURCE_ROOT}/common/game/observation.cc
  ${TAXIRL_SOURCE_ROOT}/common/game/render.cc
  ${TAXIRL_SOURCE_ROOT}/common/base/status.cc
  ${TAXIRL_SOURCE_ROOT}/common/game/tabular_model.cc
  ${TAXIRL_SOURCE_ROOT}/common/game/taxi_world.cc
  ${TAXIRL_SOURCE_ROOT}/learner/tabular/bellman_model.cc
  ${TAXIRL_SOURCE_ROOT}/learner/tabular/exact_score.cc
  ${TAXIRL_SOURCE_ROOT}/learner/tabular/option_checks.cc
  ${TAXIRL_SOURCE_ROOT}/learner/tabular/policy_evaluation.cc
  ${TAXIRL_SOURCE_ROOT}/learner/tabular/policy_iteration.cc
  ${TAXIRL_SOURCE_ROOT}/learner/tabular/value_iteration.cc
  src/vector_env.cc)
set_target_properties(taxirl_engine_pic PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(taxirl_engine_pic PUBLIC ${TAXIRL_SOURCE_ROOT})
target_link_libraries(taxirl_engine_pic PUBLIC Eigen3::Eigen)

set(TAXIRL_PYTHON_PACKAGE ${CMAKE_BINARY_DIR}/python/taxirl)
# NO_EXTRAS: no link-time optimisation; the engine it calls is compiled apart anyway.
pybind11_add_module(_taxirl NO_EXTRAS src/module.cc)
target_link_libraries(_taxirl PRIVATE taxirl_engine_pic)
set_target_properties(_taxirl PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${TAXIRL_PYTHON_PACKAGE})

# The pure-Python part and the stubs, copied beside the extension at every build.
file(GLOB TAXIRL_PYTHON_FILES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/taxirl/*.py ${CMAKE_CURRENT_SOURCE_DIR}/taxirl/*.pyi
  ${CMAKE_CURRENT_SOURCE_DIR}/taxirl/py.typed)
set(TAXIRL_PYTHON_COPIES)
foreach(file ${TAXIRL_PYTHON_FILES})
  get_filename_component(name ${file} NAME)
  add_custom_command(OUTPUT ${TAXIRL_PYTHON_PACKAGE}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${file} ${TAXIRL_PYTHON_PACKAGE}/${name}
    DEPENDS ${file})
  list(APPEND TAXIRL_PYTHON_COPIES ${TAXIRL_PYTHON_PACKAGE}/${name})
endforeach()
add_custom_target(taxirl_python ALL DEPENDS _taxirl ${TAXIRL_PYTHON_COPIES})

if(TAXIRL_BUILD_TESTS)
  # Prints the C++ simulator's trajectory for a seed and a list of actions, for the tests
  # that hold the module to it (python/tests/test_trajectories.py).
  add_executable(taxirl_trajectory_reference tests/trajectory_reference.cc)
  target_link_libraries(taxirl_trajectory_reference PRIVATE taxirl_common)

  # pytest exits 5 when it collects no test: that is a failure here too.
  add_test(NAME python_tests
    COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_tests PROPERTIES TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;TAXIRL_BINARY_DIR=${CMAKE_BINARY_DIR};TAXIRL_SOURCE_DIR=${CMAKE_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
endif()
