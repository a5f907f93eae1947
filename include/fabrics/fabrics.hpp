/// \file
/// Everything in include/fabrics. Units: SI (m, rad, s, kg).
#pragma once

#include <fabrics/core/core.hpp>
#include <fabrics/robot/robot.hpp>
#include <fabrics/robots/robots.hpp>
#include <fabrics/robots/registry.hpp>
#include <fabrics/world/clearance.hpp>
#include <fabrics/world/collision.hpp>
#include <fabrics/world/world.hpp>
#include <fabrics/components/components.hpp>
#include <fabrics/controller.hpp>
#include <fabrics/sim/simulator.hpp>
#include <fabrics/sim/problem_set.hpp>
#include <fabrics/sim/scenes.hpp>
#include <fabrics/sim/evaluation.hpp>
#include <fabrics/io.hpp>
#include <fabrics/version.hpp>
