# The compiled kernels (src/tetherplan/_kernels.cpp), built by scikit-build-core with nanobind.
cmake_minimum_required(VERSION 3.18...3.31)
project(tetherplan LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# No -ffast-math: the kernels must give the NumPy oracle's numbers (tests/reference.py).
nanobind_add_module(_kernels NB_STATIC src/tetherplan/_kernels.cpp)
# Nor contracted multiply-adds (GCC's default in gnu++ modes where the target has FMA): the
# trajectory kernel reproduces the NumPy reading bit for bit, which rounds every product.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(_kernels PRIVATE -ffp-contract=off)
endif()
# Coal's narrow phase (kernels_src/narrow.hpp) on the geometries Pinocchio's Python objects hold: Coal's headers and
# library, Boost.Python's (to read those objects) and Eigen's, from the cmeel wheels the build requires (pyproject.toml).
# At run time the same libraries come from the wheels pin installs beside this package.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE cmeel_prefixes ERROR_QUIET)
string(REPLACE ":" ";" cmeel_prefixes "${cmeel_prefixes}")
find_path(COAL_INCLUDE coal/collision.h PATHS ${cmeel_prefixes} PATH_SUFFIXES include NO_DEFAULT_PATH REQUIRED)
find_path(EIGEN_INCLUDE Eigen/Core PATHS ${cmeel_prefixes} PATH_SUFFIXES include/eigen3 NO_DEFAULT_PATH REQUIRED)
find_library(COAL_LIBRARY coal PATHS ${cmeel_prefixes} PATH_SUFFIXES lib NO_DEFAULT_PATH REQUIRED)
find_library(BOOST_PYTHON_LIBRARY boost_python${Python_VERSION_MAJOR}${Python_VERSION_MINOR} PATHS ${cmeel_prefixes}
  PATH_SUFFIXES lib NO_DEFAULT_PATH REQUIRED)
target_include_directories(_kernels SYSTEM PRIVATE ${COAL_INCLUDE} ${EIGEN_INCLUDE})
target_link_libraries(_kernels PRIVATE ${COAL_LIBRARY} ${BOOST_PYTHON_LIBRARY})
# site-packages/tetherplan/_kernels.so finds them in site-packages/cmeel.prefix/lib.
set_target_properties(_kernels PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib" BUILD_WITH_INSTALL_RPATH ON)
install(TARGETS _kernels LIBRARY DESTINATION tetherplan)
install(DIRECTORY config/ DESTINATION tetherplan/config)
install(DIRECTORY urdf/ DESTINATION tetherplan/urdf)
