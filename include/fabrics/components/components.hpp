/// \file
/// The thesis's fabric components (section 3.3) and the component concept: end-effector and
/// joint-space attractors, repulsion from obstacles, self-collision and joint limits, over one
/// shared kinematics pass per tick (TickKinematics). Units: SI.
#pragma once

#include <fabrics/components/attractors.hpp>
#include <fabrics/components/component.hpp>
#include <fabrics/components/repulsion.hpp>
