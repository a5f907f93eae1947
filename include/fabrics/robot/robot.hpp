/// \file
/// Robot layer: models, kinematics, dynamics, URDF loading.
#pragma once

#include <fabrics/robot/dynamics.hpp>
#include <fabrics/robot/ik.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robot/model.hpp>
#include <fabrics/robot/urdf.hpp>
