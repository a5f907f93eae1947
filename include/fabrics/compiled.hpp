/// \file
/// The definitions of the library's compiled non-template functions (FABRICS_COMPILED in
/// core/types.hpp): included by exactly one translation unit of fabrics::instantiations, which
/// compiles them once as ordinary functions. Header-only use never includes it (each `*_impl.hpp`
/// is included by its own header there).
#pragma once

#ifndef FABRICS_EXTERN_TEMPLATES
#error "fabrics/compiled.hpp is fabrics::instantiations' (compile it with FABRICS_EXTERN_TEMPLATES)"
#endif

#include <fabrics/robot/urdf_impl.hpp>
#include <fabrics/sim/problem_set_impl.hpp>
