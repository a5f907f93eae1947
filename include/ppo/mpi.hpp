/// \file
/// Data-parallel PPO over MPI (CMake target fabrics::ppo_mpi; Open MPI from Debian's libopenmpi-dev).
///
/// \code
///   ppo::MpiSession mpi(argc, argv);                      // MPI_Init … MPI_Finalize
///   auto comm = std::make_shared<ppo::MpiCollective>();    // MPI_COMM_WORLD
///   ppo::PPO<MyEnv> algo(my_envs, model, config, comm);     // same config on every rank
///   algo.train(total_steps);                               // steps of all ranks together
///   if (comm->rank() == 0) { /* logs */ }
///   algo.save_checkpoint("ckpt.safetensors");              // collective; rank 0 writes
/// \endcode
/// and `mpirun -np K ./my_trainer`. What is merged over ranks, and how environments and seeds are
/// numbered, is described in ppo/algorithm.hpp.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include <ppo/collective.hpp>
#include <ppo/error.hpp>

namespace ppo {

namespace internal {
inline void mpi_check(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(code, text, &len);
  throw Error(std::string("MPI: ") + what + " failed: " + std::string(text, static_cast<std::size_t>(len)));
}
}  // namespace internal

/// MPI_Init on construction (unless MPI is initialised already), MPI_Finalize on destruction (if it
/// initialised). Errors of MPI calls are returned, not fatal, and become ppo::Error.
class MpiSession {
 public:
  /// Initialises MPI with the program's arguments.
  MpiSession(int& argc, char**& argv) {
    int done = 0;
    MPI_Initialized(&done);
    if (!done) {
      internal::mpi_check(MPI_Init(&argc, &argv), "MPI_Init");
      owner_ = true;
    }
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  }
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  ~MpiSession() {
    if (owner_) MPI_Finalize();
  }
  /// Whether this process was started by an MPI launcher (mpirun/mpiexec of Open MPI, MPICH or a
  /// PMI/PMIx resource manager), read from the environment; a plain start is a single process.
  static bool launched() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
      if (std::getenv(v)) return true;
    return false;
  }

 private:
  bool owner_ = false;
};

/// ppo::Collective over an MPI communicator (MPI_COMM_WORLD unless given). Sums use MPI_Allreduce,
/// which gives every rank the same result; gathers are in rank order.
class MpiCollective final : public Collective {
 public:
  /// Uses \p comm (not duplicated; it must outlive this object).
  explicit MpiCollective(MPI_Comm comm = MPI_COMM_WORLD) : comm_(comm) {
    internal::mpi_check(MPI_Comm_rank(comm_, &rank_), "MPI_Comm_rank");
    internal::mpi_check(MPI_Comm_size(comm_, &size_), "MPI_Comm_size");
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void allreduce_sum(float* data, std::size_t n) override { sum(data, n, MPI_FLOAT); }
  void allreduce_sum(double* data, std::size_t n) override { sum(data, n, MPI_DOUBLE); }
  std::vector<std::uint64_t> allgather(const std::vector<std::uint64_t>& send) override {
    int mine = count(send.size());
    std::vector<int> counts(static_cast<std::size_t>(size_)), displs(counts.size());
    internal::mpi_check(MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, comm_), "MPI_Allgather");
    std::size_t total = 0;
    for (std::size_t r = 0; r < counts.size(); ++r) displs[r] = count(total), total += static_cast<std::size_t>(counts[r]);
    std::vector<std::uint64_t> out(total);
    internal::mpi_check(MPI_Allgatherv(send.data(), mine, MPI_UINT64_T, out.data(), counts.data(), displs.data(),
                                     MPI_UINT64_T, comm_),
                      "MPI_Allgatherv");
    return out;
  }
  void broadcast(void* data, std::size_t n, int root) override {
    for (std::size_t at = 0; at < n; at += kChunk) {
      const std::size_t len = std::min(kChunk, n - at);
      internal::mpi_check(MPI_Bcast(static_cast<char*>(data) + at, count(len), MPI_BYTE, root, comm_), "MPI_Bcast");
    }
  }
  /// The communicator.
  MPI_Comm comm() const { return comm_; }

 private:
  static constexpr std::size_t kChunk = std::size_t(1) << 30;  // MPI counts are int
  static int count(std::size_t n) {
    if (n > static_cast<std::size_t>(INT32_MAX)) throw Error("MPI: message of " + std::to_string(n) + " elements is too long");
    return static_cast<int>(n);
  }
  void sum(void* data, std::size_t n, MPI_Datatype type) {
    const std::size_t elem = type == MPI_FLOAT ? sizeof(float) : sizeof(double);
    for (std::size_t at = 0; at < n; at += kChunk) {
      const std::size_t len = std::min(kChunk, n - at);
      internal::mpi_check(MPI_Allreduce(MPI_IN_PLACE, static_cast<char*>(data) + at * elem, count(len), type, MPI_SUM, comm_),
                        "MPI_Allreduce");
    }
  }
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
};

}  // namespace ppo
