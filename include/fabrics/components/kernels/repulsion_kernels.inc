// The pair kernels of components/repulsion.hpp (self blocks, box passes), over one instruction
// set's lanes: compiled once per set by core/simd_foreach.hpp (see core/simd.hpp), after the batch
// kernels of core/kernels/batch_kernels.inc, whose helpers (load, store, for_span's lanes) they use.
// No include guard, no includes.
// NOLINT(build/header_guard)

/// One packet of self pairs from their quantities \p q (differences a − b of the centres (0–2),
/// velocities (3–5) and J̇q̇ (6–8), the radius sums (9) and squared centre distances (10)), written
/// at position \p i of \p out; lowers \p best by its distances ρ − r_a − r_b.
template <class L>
inline void self_pair_packet(const L* q, int i, const SelfPairOutputs& out, L& best) {
  const L rho = ep::psqrt(q[10]), rr = q[9];
  const L apart = ep::pcmp_le(ep::pset1<L>(1e-9), rho);
  const L inv = ep::pand(apart, ep::pdiv(ep::pset1<L>(1.0), rho));
  const L ux = ep::pmul(q[0], inv), uy = ep::pmul(q[1], inv), uz = ep::pmul(q[2], inv);
  const L vx = q[3], vy = q[4], vz = q[5];
  const L rate = ep::padd(ep::padd(ep::pmul(ux, vx), ep::pmul(uy, vy)), ep::pmul(uz, vz));
  const L v2 = ep::padd(ep::padd(ep::pmul(vx, vx), ep::pmul(vy, vy)), ep::pmul(vz, vz));
  const L na = ep::padd(ep::padd(ep::pmul(ux, q[6]), ep::pmul(uy, q[7])), ep::pmul(uz, q[8]));
  const L xk = ep::psub(rho, rr);
  best = ep::pmin(best, xk);
  store(out.nx + i, ux);
  store(out.ny + i, uy);
  store(out.nz + i, uz);
  store(out.x + i, ep::pselect(apart, xk, ep::pset1<L>(std::numeric_limits<double>::infinity())));
  store(out.xd + i, rate);
  store(out.jdq + i, ep::padd(na, ep::pmul(ep::psub(v2, ep::pmul(rate, rate)), inv)));
}

/// A link pair's self pairs as one dense block, with no gather and no per-pair screen: each of the
/// \p na spheres rows[0..na) of the nearer link (by-sphere columns \p a[0..9)) against the \p nb
/// slots (a multiple of kSelfSlots) of the farther link in \p b (column c at b + c·\p stride).
/// Lane i·nb + j gets the normal (c_a − c_b)/ρ, distance x = ρ − rr (+∞ where the centres
/// coincide: no direction, no term), rate ẋ and J̇q̇ = nᵀ(J̇q̇_a − J̇q̇_b) + (‖Δv‖² − ẋ²)/ρ, where
/// rr = \p rr[i·nb + j] is the radius sum of a listed pair and −∞ elsewhere (the lane's x is then
/// +∞: no pair). A packet with no lane inside the activation range \p act writes its distances
/// alone (the batch rule rejects those lanes on x). Returns the least x of the block.
inline double self_block_scalars(int na, const int* rows, int nb, const double* const* a, const double* b, int stride, const double* rr,
                                 double act, const SelfPairOutputs& out) {
  using L = DoublePacket;
  L best = ep::pset1<L>(std::numeric_limits<double>::infinity());
  const L zero = ep::pset1<L>(0.0);
  for (int i = 0; i < na; ++i) {
    L ai[kSelfColumns];
    for (int c = 0; c < kSelfColumns; ++c) ai[c] = ep::pset1<L>(a[c][rows[i]]);
    for (int j = 0; j < nb; j += kDoubleLanes) {
      L q[kSelfColumns + 2];
      for (int c = 0; c < 3; ++c) q[c] = ep::psub(ai[c], load<L>(b + c * stride + j));
      q[9] = load<L>(rr + i * nb + j);
      q[10] = ep::padd(ep::padd(ep::pmul(q[0], q[0]), ep::pmul(q[1], q[1])), ep::pmul(q[2], q[2]));
      const L lim = ep::padd(q[9], ep::pset1<L>(act));  // −∞ where no pair
      if (!any_lane(ep::pand(ep::pcmp_lt(zero, lim), ep::pcmp_lt(q[10], ep::pmul(lim, lim))))) {
        // no lane in range: its distances alone (x ≥ activation, so the rule reads nothing else)
        const L xk = ep::psub(ep::psqrt(q[10]), q[9]);
        best = ep::pmin(best, xk);
        store(out.x + i * nb + j, xk);
        continue;
      }
      for (int c = 3; c < kSelfColumns; ++c) q[c] = ep::psub(ai[c], load<L>(b + c * stride + j));
      self_pair_packet(q, i * nb + j, out, best);
    }
  }
  return lanes_min(best);
}

/// Runs \p body(i, lanes) over the spheres [\p begin, \p end) of arrays of \p size entries, in packets
/// of kDoubleLanes that never leave [0, size): the last packet is moved back to end at \p size where
/// it would run past it, so lanes outside [begin, end) are computed too (on real entries) and the
/// caller ignores them; packets may overlap (they write the same values twice). Arrays shorter than
/// one packet run as single doubles. No scalar tail and no gather: the body loads straight from the
/// tick's by-sphere columns.
template <class Body>
inline void for_span(int begin, int end, int size, Body&& body) {
  if (size < kDoubleLanes) {
    for (int i = begin; i < end; ++i) body(i, 0.0);
    return;
  }
  for (int i = begin; i < end; i += kDoubleLanes) body(std::min(i, size - kDoubleLanes), ep::pset1<DoublePacket>(0.0));
}

/// Three lanes of a vector, one per axis.
template <class L>
struct Lanes3 {
  L x, y, z;
};
/// Rᵀ(x, y, z) on lanes: a world vector in the frame of a box with rotation \p R.
template <class L>
inline Lanes3<L> to_box_frame(const Eigen::Matrix3d& R, const L& x, const L& y, const L& z) {
  auto k = [](double v) { return ep::pset1<L>(v); };
  return {ep::padd(ep::padd(ep::pmul(k(R(0, 0)), x), ep::pmul(k(R(1, 0)), y)), ep::pmul(k(R(2, 0)), z)),
          ep::padd(ep::padd(ep::pmul(k(R(0, 1)), x), ep::pmul(k(R(1, 1)), y)), ep::pmul(k(R(2, 1)), z)),
          ep::padd(ep::padd(ep::pmul(k(R(0, 2)), x), ep::pmul(k(R(1, 2)), y)), ep::pmul(k(R(2, 2)), z))};
}
/// R(x, y, z) on lanes: a box-frame vector in the world.
template <class L>
inline Lanes3<L> to_world(const Eigen::Matrix3d& R, const L& x, const L& y, const L& z) {
  auto k = [](double v) { return ep::pset1<L>(v); };
  return {ep::padd(ep::padd(ep::pmul(k(R(0, 0)), x), ep::pmul(k(R(0, 1)), y)), ep::pmul(k(R(0, 2)), z)),
          ep::padd(ep::padd(ep::pmul(k(R(1, 0)), x), ep::pmul(k(R(1, 1)), y)), ep::pmul(k(R(1, 2)), z)),
          ep::padd(ep::padd(ep::pmul(k(R(2, 0)), x), ep::pmul(k(R(2, 1)), y)), ep::pmul(k(R(2, 2)), z))};
}

/// A box's signed distances x = d − r of the spheres [\p begin, \p end) (for_span's packets over
/// arrays of \p size entries) with centres \p cx, \p cy, \p cz and radii \p r, into x[s]: d =
/// ‖max(q, 0)‖ + min(max qₖ, 0), q = |Rᵀ(c − t)| − h.
inline void box_distances(int begin, int end, int size, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& h,
                          const double* cx, const double* cy, const double* cz, const double* r, double* x) {
  for_span(begin, end, size, [&](int i, auto tag) {
    using L = decltype(tag);
    auto k = [](double v) { return ep::pset1<L>(v); };
    const L zero = ep::pzero(tag);
    const L dx = ep::psub(load<L>(cx + i), k(t.x())), dy = ep::psub(load<L>(cy + i), k(t.y())), dz = ep::psub(load<L>(cz + i), k(t.z()));
    const Lanes3<L> l = to_box_frame(R, dx, dy, dz);
    const L lx = l.x, ly = l.y, lz = l.z;
    const L qx = ep::psub(ep::pabs(lx), k(h.x())), qy = ep::psub(ep::pabs(ly), k(h.y())), qz = ep::psub(ep::pabs(lz), k(h.z()));
    const L ox = ep::pmax(qx, zero), oy = ep::pmax(qy, zero), oz = ep::pmax(qz, zero);
    const L qm = ep::pmax(ep::pmax(qx, qy), qz);
    const L d = ep::padd(ep::psqrt(ep::padd(ep::padd(ep::pmul(ox, ox), ep::pmul(oy, oy)), ep::pmul(oz, oz))), ep::pmin(qm, zero));
    store(x + i, ep::psub(d, load<L>(r + i)));
  });
}


/// Every scalar of a box's sphere pairs in one branch-free pass over the spheres [\p begin, \p end)
/// (for_span's packets over arrays of \p size entries), with no gather: the signed distances x = d −
/// r (as box_distances), the world normals of Obstacle::surface_local (inside: the nearest face's,
/// the first on ties; outside: to the closest point), the rates ẋ = nᵀv and J̇q̇ = nᵀ(J̇q̇) + vᵀ∇²d v
/// (0 inside and over a face: flat), each written at the sphere's index. Returns the least x over
/// [begin, end).
inline double box_pair_scalars(int begin, int end, int size, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& h,
                               const BoxPairInputs& in, const BoxPairOutputs& out) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  DoublePacket least = ep::pset1<DoublePacket>(inf);
  double least1 = inf;  // arrays shorter than a packet: single doubles
  for_span(begin, end, size, [&](int i, auto tag) {
    using L = decltype(tag);
    auto k = [](double v) { return ep::pset1<L>(v); };
    const L zero = ep::pzero(tag), one = k(1.0);
    const L dx = ep::psub(load<L>(in.cx + i), k(t.x())), dy = ep::psub(load<L>(in.cy + i), k(t.y())),
            dz = ep::psub(load<L>(in.cz + i), k(t.z()));
    const Lanes3<L> l = to_box_frame(R, dx, dy, dz);  // the centre in the box frame
    const L lx = l.x, ly = l.y, lz = l.z;
    const L qx = ep::psub(ep::pabs(lx), k(h.x())), qy = ep::psub(ep::pabs(ly), k(h.y())), qz = ep::psub(ep::pabs(lz), k(h.z()));
    const L ox = ep::pcmp_lt(zero, qx), oy = ep::pcmp_lt(zero, qy), oz = ep::pcmp_lt(zero, qz);  // outside along each axis
    const L out_any = ep::por(ep::por(ox, oy), oz);
    // the differences to the closest point (0 along the axes within the box); ‖e‖ = ‖max(q, 0)‖
    const L ex = ep::psub(lx, ep::pmin(ep::pmax(lx, k(-h.x())), k(h.x())));
    const L ey = ep::psub(ly, ep::pmin(ep::pmax(ly, k(-h.y())), k(h.y())));
    const L ez = ep::psub(lz, ep::pmin(ep::pmax(lz, k(-h.z())), k(h.z())));
    const L dist = ep::psqrt(ep::padd(ep::padd(ep::pmul(ex, ex), ep::pmul(ey, ey)), ep::pmul(ez, ez)));
    const L qm = ep::pmax(ep::pmax(qx, qy), qz);
    const L xs = ep::psub(ep::padd(dist, ep::pmin(qm, zero)), load<L>(in.r + i));
    store(out.x + i, xs);
    const L lane = ep::plset<L>(static_cast<double>(i));  // lanes outside [begin, end) do not count
    const L span = ep::pand(ep::pcmp_le(k(static_cast<double>(begin)), lane), ep::pcmp_lt(lane, k(static_cast<double>(end))));
    if constexpr (std::is_same<L, double>::value)
      least1 = std::min(least1, ep::pselect(span, xs, inf));
    else
      least = ep::pmin(least, ep::pselect(span, xs, k(inf)));
    const L inv = ep::pand(out_any, ep::pdiv(one, dist));
    // inside: ±e_k of the largest q
    const L fx = ep::pand(ep::pcmp_le(qy, qx), ep::pcmp_le(qz, qx));
    const L fy = ep::pandnot(ep::pcmp_le(qz, qy), fx);
    const L fz = ep::pandnot(ep::pandnot(ep::ptrue(tag), fx), fy);
    auto face = [&](const L& f, const L& l) { return ep::pand(f, ep::pselect(ep::pcmp_le(zero, l), one, k(-1.0))); };
    const L ux = ep::pselect(out_any, ep::pmul(ex, inv), face(fx, lx));
    const L uy = ep::pselect(out_any, ep::pmul(ey, inv), face(fy, ly));
    const L uz = ep::pselect(out_any, ep::pmul(ez, inv), face(fz, lz));
    // the velocity in the box frame: Rᵀ v
    const L rx = load<L>(in.vx + i), ry = load<L>(in.vy + i), rz = load<L>(in.vz + i);
    const Lanes3<L> b = to_box_frame(R, rx, ry, rz);
    const L bx = b.x, by = b.y, bz = b.z;
    const L bx2 = ep::pmul(bx, bx), by2 = ep::pmul(by, by), bz2 = ep::pmul(bz, bz);
    const L along = ep::padd(ep::padd(ep::pandnot(bx2, ox), ep::pandnot(by2, oy)), ep::pandnot(bz2, oz));  // axes within the box
    const L nv = ep::padd(ep::padd(ep::pmul(ux, bx), ep::pmul(uy, by)), ep::pmul(uz, bz));
    // more than one axis outside: an edge or a corner, curved
    const L edge = ep::por(ep::por(ep::pand(ox, oy), ep::pand(ox, oz)), ep::pand(oy, oz));
    const L curvature =
        ep::pand(edge, ep::pmul(ep::psub(ep::psub(ep::padd(ep::padd(bx2, by2), bz2), ep::pmul(nv, nv)), along), inv));
    const Lanes3<L> w = to_world(R, ux, uy, uz);  // the normal in the world
    const L wx = w.x, wy = w.y, wz = w.z;
    store(out.nx + i, wx);
    store(out.ny + i, wy);
    store(out.nz + i, wz);
    store(out.xd + i, ep::padd(ep::padd(ep::pmul(wx, rx), ep::pmul(wy, ry)), ep::pmul(wz, rz)));
    const L acc = ep::padd(ep::padd(ep::pmul(wx, load<L>(in.ax + i)), ep::pmul(wy, load<L>(in.ay + i))), ep::pmul(wz, load<L>(in.az + i)));
    store(out.jdq + i, ep::padd(acc, curvature));
  });
  return std::min(least1, lanes_min(least));
}
