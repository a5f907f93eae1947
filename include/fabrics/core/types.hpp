/// \file
/// Basic types of the fabrics library: fixed-size Eigen aliases and the error type.
/// Units: SI throughout (m, rad, s, kg).
#pragma once

#include <Eigen/Core>

#include <stdexcept>
#include <string>

/// The DOFs that fabrics::instantiations compiles (its CMake target builds the same two). With that
/// target (it defines FABRICS_EXTERN_TEMPLATES), `FABRICS_EXTERN_COMMON_DOFS(LIST)` at the end of a
/// heavy header declares `LIST(extern, 6) LIST(extern, 7)`, so including the header does not
/// instantiate them; header-only, it is empty.
#ifdef FABRICS_EXTERN_TEMPLATES
#define FABRICS_EXTERN_COMMON_DOFS(LIST) LIST(extern, 6) LIST(extern, 7)
#else
#define FABRICS_EXTERN_COMMON_DOFS(LIST)
#endif

/// The linkage of the library's heavy non-template functions (the URDF parse, the problem-set JSON
/// reader and writer): `inline`, defined in their `*_impl.hpp` header, in header-only use; with
/// fabrics::instantiations (FABRICS_EXTERN_TEMPLATES) ordinary functions whose one definition the
/// library compiles (fabrics/compiled.hpp), and their headers include neither the definitions nor
/// the third-party headers those need (urdfdom, nlohmann/json's parser).
#ifdef FABRICS_EXTERN_TEMPLATES
#define FABRICS_COMPILED
#else
#define FABRICS_COMPILED inline
#endif

namespace fabrics {

/// Column vector of compile-time size N (Eigen::Dynamic allowed only for runtime counts).
template <int N>
using Vec = Eigen::Matrix<double, N, 1>;

namespace internal {
template <class T>
struct identity {
  using type = T;
};
}  // namespace internal

/// Vec<N> as a function parameter that does not take part in template deduction, so Eigen
/// expressions (e.g. Vec<N>::Zero()) can be passed where N is deduced from another argument.
template <int N>
using VecIn = typename internal::identity<Vec<N>>::type;

/// Matrix of compile-time size R x C.
template <int R, int C>
using Mat = Eigen::Matrix<double, R, C>;

/// The one exception type of the library. Every rejected input throws it, and its message names
/// the file, field, joint, term or tensor at fault.
struct Error : std::runtime_error {
  /// Builds an error carrying \p what as its message.
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace fabrics
