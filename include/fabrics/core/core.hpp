/// \file
/// The Eigen-only core of fabrics: spec algebra, energies, geometries, potentials, expressions.
#pragma once

#include <fabrics/core/energies.hpp>
#include <fabrics/core/expressions.hpp>
#include <fabrics/core/pair_batch.hpp>
#include <fabrics/core/random.hpp>
#include <fabrics/core/geometries.hpp>
#include <fabrics/core/potentials.hpp>
#include <fabrics/core/spec.hpp>
#include <fabrics/core/types.hpp>
