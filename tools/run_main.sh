#!/usr/bin/env bash
# The README's main job: installs what is missing, builds in Release, runs the reach example (the
# Panda reaching behind a box; trajectory in build/release/reach_trajectory.csv) and the benchmarks
# (medians of 5 repetitions), the ppo example and the ppo benchmarks, the pure-fabrics evaluation
# baseline (tools/baseline.sh), the data-parallel update on 1 and 2 MPI ranks, then a short training run of the example trainer (300k policy
# steps, about 5 minutes on 2 cores; 270 s on the 2-core AVX-512 AMD EPYC, 2026-12-24) and its policy against pure fabrics on 100 held-out problems.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install_deps.sh
cmake --workflow --preset release
./build/release/examples/reach build/release/reach_trajectory.csv
./build/release/examples/custom_term  # a user-written component (examples/custom_term) in the default controller
./build/release/examples/fabric_2link
# The Python module (where python3-dev and pybind11-dev are found): the reach example from Python and
# the binding's overhead per call (README "Python").
if ls build/release/python/fabrics*.so >/dev/null 2>&1; then
  PYTHONPATH=build/release/python /usr/bin/python3 examples/python/reach.py
  PYTHONPATH=build/release/python /usr/bin/python3 bench/bench_python.py
fi
(cd build/release && ./examples/ppo_point_mass)
for b in bench_controller bench_controller_native bench_robot bench_core; do
  "./build/release/bench/$b" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
done
# ppo: Pendulum training (300k steps) and thesis-network throughput, portable and -march=native.
./build/release/bench/bench_ppo --benchmark_filter='Pendulum|Single|/4096/'
./build/release/bench/bench_ppo_native
# The trainer: environment step, BPS, reaction time, whole PPO updates.
./build/release/bench/bench_trainer
./build/release/bench/bench_trainer_native --benchmark_filter=TrainUpdate
# Data-parallel PPO: the thesis's network update on 1 and 2 MPI ranks (where MPI was found).
if [ -x ./build/release/bench/bench_ppo_mpi ]; then
  mpi=(mpirun --oversubscribe --mca btl self,vader)
  [ "$(id -u)" -eq 0 ] && mpi+=(--allow-run-as-root)
  for k in 1 2; do
    OMPI_MCA_btl_vader_single_copy_mechanism=none "${mpi[@]}" -np "$k" ./build/release/bench/bench_ppo_mpi --benchmark_filter=threads:1
  done
fi
# Pure-fabrics baseline on the MotionBenchMaker Panda scenes and the procedural families (README).
tools/baseline.sh 2
# Short training run, then the policy vs pure fabrics on held-out wall problems (table).
tools/train_eval.sh examples/trainer/configs/main_job.json build/main_job 100
