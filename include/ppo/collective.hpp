/// \file
/// Collective operations for data-parallel training, and the statistics PPO merges with them.
///
/// ppo::PPO talks to the other processes of a data-parallel run only through ppo::Collective, so the
/// core stays dependency-free: a single process uses SingleProcess (every operation the identity);
/// `ppo/mpi.hpp` (CMake target fabrics::ppo_mpi) implements it over MPI. Every operation is
/// collective: all processes call it in the same order with the same sizes, and all of them get the
/// same result.
#pragma once

#include <Eigen/Dense>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <ppo/error.hpp>
#include <ppo/normalizers.hpp>

namespace ppo {

/// The processes of one data-parallel run (rank 0 … size − 1).
class Collective {
 public:
  virtual ~Collective() = default;
  /// This process's rank.
  virtual int rank() const = 0;
  /// Number of processes.
  virtual int size() const = 0;
  /// Element-wise sum over all processes, in place; every process gets the same sums.
  virtual void allreduce_sum(float* data, std::size_t n) = 0;
  /// Element-wise sum over all processes, in place; every process gets the same sums.
  virtual void allreduce_sum(double* data, std::size_t n) = 0;
  /// Concatenation, in rank order, of every process's \p send (lengths may differ per process).
  virtual std::vector<std::uint64_t> allgather(const std::vector<std::uint64_t>& send) = 0;
  /// Copies rank \p root's \p n bytes at \p data to every process.
  virtual void broadcast(void* data, std::size_t n, int root) = 0;
};

/// One process: rank 0 of 1; every operation leaves its data as it is.
class SingleProcess final : public Collective {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void allreduce_sum(float*, std::size_t) override {}
  void allreduce_sum(double*, std::size_t) override {}
  std::vector<std::uint64_t> allgather(const std::vector<std::uint64_t>& send) override { return send; }
  void broadcast(void*, std::size_t, int) override {}
};

/// Adds the columns of \p x of every process to \p stats (Chan et al.'s parallel merge written as two
/// all-reduces: global mean from Σnᵢμᵢ, then global M₂ = Σ[M₂ᵢ + nᵢ(μᵢ − μ)²]), so every process ends
/// with the statistics of the concatenated data. With one process this is exactly stats.update(x).
template <class Derived>
void update_global(RunningMeanStd& stats, const Eigen::MatrixBase<Derived>& x, Collective& comm) {
  if (comm.size() == 1) {
    stats.update(x);
    return;
  }
  const Eigen::Index d = stats.dim();
  if (x.rows() != d)
    throw Error("update_global: batch has " + std::to_string(x.rows()) + " features, expected " + std::to_string(d));
  const double n = static_cast<double>(x.cols());
  Eigen::VectorXd local_mean = Eigen::VectorXd::Zero(d);
  if (n > 0) local_mean = x.template cast<double>().rowwise().mean();
  Eigen::VectorXd buf(d + 1);
  buf.head(d) = local_mean * n;
  buf(d) = n;
  comm.allreduce_sum(buf.data(), static_cast<std::size_t>(buf.size()));
  const double total = buf(d);
  if (total <= 0) return;
  const Eigen::VectorXd mean = buf.head(d) / total;
  Eigen::VectorXd m2 = Eigen::VectorXd::Zero(d);
  if (n > 0) {
    m2 = (x.template cast<double>().colwise() - local_mean).array().square().rowwise().sum().matrix();
    m2 += (local_mean - mean).cwiseAbs2() * n;
  }
  comm.allreduce_sum(m2.data(), static_cast<std::size_t>(m2.size()));
  stats.merge_moments(mean, m2, total);
}

/// Mean and sample standard deviation (n − 1) of the \p n values at \p x of all processes together.
/// Returns {mean, sd, global n}.
template <class S>
Eigen::Vector3d global_mean_sd(const S* x, Eigen::Index n, Collective& comm) {
  double s[2] = {0, static_cast<double>(n)};
  for (Eigen::Index i = 0; i < n; ++i) s[0] += static_cast<double>(x[i]);
  comm.allreduce_sum(s, 2);
  const double mean = s[1] > 0 ? s[0] / s[1] : 0.0;
  double ss = 0;
  for (Eigen::Index i = 0; i < n; ++i) ss += (static_cast<double>(x[i]) - mean) * (static_cast<double>(x[i]) - mean);
  comm.allreduce_sum(&ss, 1);
  return {mean, s[1] > 1 ? std::sqrt(ss / (s[1] - 1)) : 0.0, s[1]};
}

}  // namespace ppo
