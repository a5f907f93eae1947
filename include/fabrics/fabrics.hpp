/// \file
/// Everything in include/fabrics. Units: SI (m, rad, s, kg).
#pragma once

#include <fabrics/core/core.hpp>
#include <fabrics/version.hpp>
