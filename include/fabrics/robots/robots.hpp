/// \file
/// The bundled compile-time robot models: robots::panda() (7 DOF) and robots::ur5e() (6 DOF).
#pragma once

#include <fabrics/robots/panda.hpp>
#include <fabrics/robots/ur5e.hpp>
