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
install(TARGETS _kernels LIBRARY DESTINATION tetherplan)
install(DIRECTORY config/ DESTINATION tetherplan/config)
install(DIRECTORY urdf/ DESTINATION tetherplan/urdf)
