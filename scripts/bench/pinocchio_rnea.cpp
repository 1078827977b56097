// Pinocchio's RNEA and CRBA on the Panda, timed the way shared/model/benches/rnea_panda.rs times
// frictiond's: the same 1024 random states (SplitMix64, seed 21: q in [-pi, pi], v and a in
// [-3, 3] rad/s, rad/s^2, drawn q, v, a per state), cycled through in batches of CALLS calls,
// median of BATCHES batches in ns per call after 3 warm-up batches. Built and run by
// scripts/bench-pinocchio.sh.
//
// The model is the one frictiond uses: the URDF with its root link panda_link0 as the fixed base,
// every joint but panda_joint1..7 (the two fingers) locked at 0 with buildReducedModel, gravity
// [0, 0, -9.81], no armature.
//
// Usage: pinocchio_rnea URDF [BATCHES CALLS]   (default 31 100000)
// Output, "key value..." lines: joints (Pinocchio's joint types); tau and mass (upper triangle,
// row by row) at q = [0.1, -0.5, 0.2, -2.0, 0.3, 1.5, 0.7], v = 0.3, a = -0.2; state_checksum
// (sum of all states, to check both benches drew the same); then "<op>_ns <median> <min> <max>"
// for rnea, crba_local and crba_world (crba fills the upper triangle only).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/joint-configuration.hpp"
#include "pinocchio/algorithm/model.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/multibody.hpp"
#include "pinocchio/parsers/urdf.hpp"

namespace {

constexpr int kStates = 1024;  // a power of two: the state index is i & (kStates - 1)
constexpr int kWarmup = 3;

// SplitMix64, the same generator and mapping to [0, 1) as the Rust bench.
struct Rng {
  uint64_t s;
  double next() {
    s += 0x9E3779B97F4A7C15ull;
    uint64_t z = s;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return double(z >> 11) / double(uint64_t(1) << 53);
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * next(); }
};

// Google Benchmark's DoNotOptimize: the value escapes to memory the compiler cannot see through.
template <class T>
inline void escape(T const &value) {
  asm volatile("" : : "r"(&value) : "memory");
}

template <class F>
void measure(const char *name, int batches, long calls, F &&call) {
  std::vector<double> ns;
  for (int b = 0; b < kWarmup + batches; ++b) {
    auto t0 = std::chrono::steady_clock::now();
    for (long i = 0; i < calls; ++i) call(int(i & (kStates - 1)));
    auto t1 = std::chrono::steady_clock::now();
    if (b >= kWarmup)
      ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / double(calls));
  }
  std::sort(ns.begin(), ns.end());
  std::printf("%s_ns %.2f %.2f %.2f\n", name, ns[ns.size() / 2], ns.front(), ns.back());
}

}  // namespace

int main(int argc, char **argv) {
  if (argc != 2 && argc != 4) {
    std::fprintf(stderr, "usage: %s URDF [BATCHES CALLS]\n", argv[0]);
    return 2;
  }
  const int batches = argc == 4 ? std::atoi(argv[2]) : 31;
  const long calls = argc == 4 ? std::atol(argv[3]) : 100000;

  pinocchio::Model full;
  pinocchio::urdf::buildModel(argv[1], full);
  // Keep the seven arm joints, lock everything else (the fingers) at the neutral position, 0.
  std::vector<pinocchio::JointIndex> lock;
  for (pinocchio::JointIndex j = 1; j < pinocchio::JointIndex(full.njoints); ++j) {
    const std::string &name = full.names[j];
    bool arm = false;
    for (int k = 1; k <= 7; ++k) arm |= name == "panda_joint" + std::to_string(k);
    if (!arm) lock.push_back(j);
  }
  const Eigen::VectorXd q0 = pinocchio::neutral(full);
  pinocchio::Model model = pinocchio::buildReducedModel(full, lock, q0);
  if (model.nq != 7 || model.nv != 7) {
    std::fprintf(stderr, "reduced model has nq %d nv %d, expected 7\n", model.nq, model.nv);
    return 3;
  }
  for (int k = 1; k <= 7; ++k) {
    if (model.names[k] != "panda_joint" + std::to_string(k) || model.joints[k].idx_v() != k - 1) {
      std::fprintf(stderr, "joint %d of the reduced model is %s\n", k, model.names[k].c_str());
      return 3;
    }
  }
  std::printf("joints");
  for (int k = 1; k <= 7; ++k) std::printf(" %s", model.joints[k].shortname().c_str());
  std::printf("\n");
  model.gravity.linear(Eigen::Vector3d(0.0, 0.0, -9.81));
  model.armature.setZero();
  pinocchio::Data data(model);

  // The fixed state for the eye check.
  Eigen::VectorXd q(7), v(7), a(7);
  q << 0.1, -0.5, 0.2, -2.0, 0.3, 1.5, 0.7;
  v.setConstant(0.3);
  a.setConstant(-0.2);
  const Eigen::VectorXd tau = pinocchio::rnea(model, data, q, v, a);
  const Eigen::MatrixXd m = pinocchio::crba(model, data, q);  // upper triangle filled
  std::printf("tau");
  for (int i = 0; i < 7; ++i) std::printf(" %.12e", tau[i]);
  std::printf("\nmass");
  for (int i = 0; i < 7; ++i)
    for (int j = i; j < 7; ++j) std::printf(" %.12e", m(i, j));
  std::printf("\n");

  std::vector<Eigen::VectorXd> qs(kStates, Eigen::VectorXd(7)), vs = qs, as = qs;
  Rng rng{21};
  double checksum = 0.0;
  for (int k = 0; k < kStates; ++k) {
    for (int i = 0; i < 7; ++i) qs[k][i] = rng.uniform(-M_PI, M_PI);
    for (int i = 0; i < 7; ++i) vs[k][i] = rng.uniform(-3.0, 3.0);
    for (int i = 0; i < 7; ++i) as[k][i] = rng.uniform(-3.0, 3.0);
    checksum += qs[k].sum() + vs[k].sum() + as[k].sum();
  }
  std::printf("state_checksum %.12e\n", checksum);
  std::fflush(stdout);

  measure("rnea", batches, calls, [&](int k) {
    escape(qs[k]);
    escape(pinocchio::rnea(model, data, qs[k], vs[k], as[k]));
  });
  measure("crba_local", batches, calls, [&](int k) {
    escape(qs[k]);
    escape(pinocchio::crba(model, data, qs[k], pinocchio::Convention::LOCAL));
  });
  measure("crba_world", batches, calls, [&](int k) {
    escape(qs[k]);
    escape(pinocchio::crba(model, data, qs[k], pinocchio::Convention::WORLD));
  });
  return 0;
}
