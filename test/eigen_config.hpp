// Force-included in every test translation unit (before Eigen): Eigen's assertions throw, so a
// test can show that the malloc guard really fires, and EIGEN_RUNTIME_NO_MALLOC arms the guard.
#pragma once
#include <stdexcept>
#ifndef EIGEN_RUNTIME_NO_MALLOC
#define EIGEN_RUNTIME_NO_MALLOC
#endif
#define eigen_assert(x) \
  do {                  \
    if (!(x)) throw std::logic_error("eigen_assert failed: " #x); \
  } while (false)
