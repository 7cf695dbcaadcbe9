// What every part of the compiled kernels shares: array types with their shapes fixed, units, fresh arrays.
//
// Part of the compiled kernels (_kernels.cpp).

#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>

namespace nb = nanobind;
using namespace nb::literals;

namespace {  // internal linkage: the compiler may inline and drop what one translation unit uses

// Inputs with their shapes fixed where the definitions fix them: nanobind refuses (TypeError)
// anything else, so no kernel reads past a buffer.
template <typename T, typename... Dims>
using In = nb::ndarray<const T, nb::c_contig, nb::device::cpu, Dims...>;
using Vec = In<double, nb::ndim<1>>;
using Mat = In<double, nb::ndim<2>>;
template <ssize_t... S>
using Fixed = In<double, nb::shape<S...>>;
using Dirs = Fixed<-1, 3>;    // N unit directions
using Poses = Fixed<-1, 4, 4>;
using Rotations = Fixed<-1, 3, 3>;
using Transform4 = Fixed<4, 4>;
template <typename T>
using Out = nb::ndarray<nb::numpy, T>;

constexpr double DEG = 180.0 / M_PI;
constexpr double TWO_PI = 2.0 * M_PI;
constexpr double INF = std::numeric_limits<double>::infinity();

// A NumPy array that owns a fresh buffer of the given shape.
template <typename T>
Out<T> make(std::initializer_list<size_t> shape) {
    size_t n = 1;
    for (size_t s : shape) n *= s;
    T *data = new T[std::max<size_t>(n, 1)];
    nb::capsule owner(data, [](void *p) noexcept { delete[] static_cast<T *>(p); });
    return Out<T>(data, shape.size(), shape.begin(), owner);
}

double acos_deg(double c) { return std::acos(std::clamp(c, -1.0, 1.0)) * DEG; }  // NaN stays NaN, as np.clip

}  // namespace
