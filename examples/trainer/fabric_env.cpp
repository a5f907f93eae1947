// The trainer's environment compiled once (CMake target trainer_core): FabricEnv for the bundled
// robots' DOFs (6: UR5e, 7: Panda) and the static basis point set.
#include "fabric_env_impl.hpp"

namespace trainer {

void basis_point_set(const fabrics::World& world, const Grid& g, double cap, float* out) {
  const int P = g.size();
  const auto& obs = world.obstacles();
  const int n_obs = static_cast<int>(obs.size());
  std::array<fabrics::Aabb, 64> small;  // bounding boxes on the stack for up to 64 obstacles
  std::vector<fabrics::Aabb> large;
  fabrics::Aabb* box = small.data();
  if (n_obs > static_cast<int>(small.size())) large.resize(n_obs), box = large.data();
  for (int i = 0; i < n_obs; ++i) box[i] = obs[i].aabb();
  int last = -1;  // nearest obstacle of the previous point: neighbours usually share it, so it
                  // bounds the search at once and the boxes prune the rest
  for (int i = 0; i < g.resolution; ++i)
    for (int j = 0; j < g.resolution; ++j)
      for (int k = 0; k < g.resolution; ++k) {
        const int n = g.index(i, j, k);
        const Eigen::Vector3d b = g.node(i, j, k);
        Eigen::Vector3d v = Eigen::Vector3d::Zero();
        if (n_obs > 0) {
          int which = last >= 0 ? last : 0;
          fabrics::PointDistance best = obs[which].distance(b);
          for (int o = 0; o < n_obs; ++o) {
            if (o == which) continue;
            if (best.distance > 0 && box[o].squared_distance(b) >= best.distance * best.distance) continue;
            fabrics::PointDistance d = obs[o].distance(b);
            if (d.distance < best.distance) best = d, which = o;
          }
          last = which;
          v = best.closest - b;
          const double len = v.norm();
          if (len > cap) v *= cap / len;
        }
        for (int c = 0; c < 3; ++c) out[c * P + n] = static_cast<float>(v[c]);
      }
}

template class FabricEnv<6>;
template class FabricEnv<7>;

}  // namespace trainer
