// Must NOT compile: a would-be component that misses part of the concept. The ctest
// components.concept_* runs the compiler on it and passes when the concept's sentence is printed.
#include <fabrics/components/component.hpp>

#if defined(FABRICS_CONCEPT_NO_UPDATE)
struct NoUpdate {  // parameters and a geometry, but no update(const TickKinematics<N>&)
  struct Params {};
  NoUpdate(const fabrics::RobotModel<7>&, const Params&) {}
  fabrics::NoGeometry geometry() const { return {}; }
};
static_assert(fabrics::check_component<NoUpdate, 7>());
#else
struct NoTerm {  // parameters and update, but contributes neither a geometry nor a forcing
  struct Params {};
  NoTerm(const fabrics::RobotModel<7>&, const Params&) {}
  void update(const fabrics::TickKinematics<7>&) {}
};
static_assert(fabrics::check_component<NoTerm, 7>());
#endif
int main() {}
