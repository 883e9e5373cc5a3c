cmake_minimum_required(VERSION 3.18)
project(auv_testbed LANGUAGES C)

# MuJoCo headers and library come from the `mujoco` wheel in the build environment.
find_package(Python COMPONENTS Interpreter REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
          "import mujoco, os; print(os.path.dirname(mujoco.__file__)); print(mujoco.__version__)"
  OUTPUT_VARIABLE _mj_out OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _mj_rc)
if(NOT _mj_rc EQUAL 0)
  message(FATAL_ERROR "cannot import mujoco in the build environment")
endif()
string(REPLACE "\n" ";" _mj_lines "${_mj_out}")
list(GET _mj_lines 0 MUJOCO_DIR)
list(GET _mj_lines 1 MUJOCO_VERSION)

# The plugin uses MuJoCo's C API and ABI (mjpPlugin, mjModel/mjData layout) of this version range;
# pyproject.toml's `mujoco` requirements state the same range (tests/test_packaging.py checks both).
set(AUV_MUJOCO_MIN "4.0.1")
set(AUV_MUJOCO_BELOW "4.1")
if(MUJOCO_VERSION VERSION_LESS AUV_MUJOCO_MIN OR NOT MUJOCO_VERSION VERSION_LESS AUV_MUJOCO_BELOW)
  message(FATAL_ERROR
    "mujoco ${MUJOCO_VERSION} (at ${MUJOCO_DIR}) is outside the range the hydrodynamics plugin is "
    "written for: >=${AUV_MUJOCO_MIN},<${AUV_MUJOCO_BELOW}. Install a mujoco in that range "
    "(pip install \"mujoco>=${AUV_MUJOCO_MIN},<${AUV_MUJOCO_BELOW}\") and build again.")
endif()
find_library(MUJOCO_LIB NAMES "libmujoco.so.${MUJOCO_VERSION}" mujoco PATHS "${MUJOCO_DIR}" NO_DEFAULT_PATH REQUIRED)
message(STATUS "MuJoCo ${MUJOCO_VERSION}: ${MUJOCO_DIR}")

add_library(remus_hydro SHARED src/remus_hydro.c src/batch_loop.c src/parquet_pages.c)
target_include_directories(remus_hydro PRIVATE "${MUJOCO_DIR}/include")
target_link_libraries(remus_hydro PRIVATE "${MUJOCO_LIB}" m)
target_compile_options(remus_hydro PRIVATE -O2 -Wall -Wextra -Wno-unused-parameter)
# at run time libmujoco is the one the installed `mujoco` package ships
set_target_properties(remus_hydro PROPERTIES INSTALL_RPATH "$ORIGIN/../mujoco" BUILD_WITH_INSTALL_RPATH ON)

install(TARGETS remus_hydro LIBRARY DESTINATION auv_env/_lib)
install(DIRECTORY models/ DESTINATION auv_env/models)
install(DIRECTORY scenarios/ DESTINATION auv_env/scenarios FILES_MATCHING PATTERN "*.toml" PATTERN "*.md")
