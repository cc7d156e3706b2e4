// Pinocchio's C++ algorithms against flexarm's emitted C kernels of the same rigid arm, timed
// alternately in one process (bench/run.py, bench_pinocchio: the paper's arm held rigid).
//
// The arm comes in through bench_config.h, which bench/run.py writes into the build folder
// beside the emitted code (compile with -I that folder). It defines
//
//   BENCH_ARM, BENCH_ARM_UPPER  the arm's C prefix (canterbury_rigid) and its macros' prefix
//   BENCH_HEADER                the arm's model header, e.g. "canterbury_rigid_model.h"
//   BENCH_CALLS, BENCH_ROUNDS   calls per timing, rounds of all the timings
//   BENCH_JOINTS, bench_joint_name[], bench_joint_offset[][2]   the revolute joints in chain
//                               order, each placed at (x, y) in its parent joint's frame
//   bench_armature[]            each joint's rotor inertia
//   BENCH_BODIES, bench_body_joint[], bench_body[][6]   the rigid bodies in chain order: the
//                               joint each is appended to (1-based, 0 the universe) and its
//                               mass, centre of mass (x, y), inertia about the centre of mass
//                               (z), placement (x, y) in the joint's frame
//
// Prints "round timing ns-per-call" lines; each of flexarm's kernels is timed right after its
// Pinocchio peer.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <chrono>
#include <cstdio>
#include <vector>

#include "bench_config.h"
extern "C" {
#include BENCH_HEADER
}

// ARM(mass_matrix) -> canterbury_rigid_mass_matrix: the inner level pastes, the outer one lets
// the macro BENCH_ARM expand first
#define PASTE_(prefix, name) prefix##_##name
#define PASTE(prefix, name) PASTE_(prefix, name)
#define ARM(name) PASTE(BENCH_ARM, name)
#define ARM_MACRO(name) PASTE(BENCH_ARM_UPPER, name)

#define ARM_NQ ARM_MACRO(NQ)
#define ARM_NJ ARM_MACRO(NJ)
#define ARM_NP ARM_MACRO(NP)

static_assert(BENCH_JOINTS == ARM_NJ, "bench_config.h was written for another arm");

using namespace pinocchio;
int main() {
    Model model;
    // the chain as the spec lists it: each joint, then the bodies appended to it
    JointIndex joint[BENCH_JOINTS + 1];
    joint[0] = 0;
    for (int j = 0; j <= BENCH_JOINTS; ++j) {
        if (j > 0)
            joint[j] = model.addJoint(joint[j - 1], JointModelRZ(),
                                      SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(bench_joint_offset[j - 1][0], bench_joint_offset[j - 1][1], 0)),
                                      bench_joint_name[j - 1]);
        for (int b = 0; b < BENCH_BODIES; ++b) {
            if (bench_body_joint[b] != j)
                continue;
            const double *body = bench_body[b];
            model.appendBodyToJoint(joint[j], Inertia(body[0], Eigen::Vector3d(body[1], body[2], 0),
                                                      Eigen::Vector3d(1e-6, 1e-6, body[3]).asDiagonal()),
                                    SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(body[4], body[5], 0)));
        }
    }
    model.armature = Eigen::VectorXd(model.nv);
    for (int j = 0; j < BENCH_JOINTS; ++j)
        model.armature[j] = bench_armature[j];
    Data data(model);
    const int sets = 64;
    std::vector<Eigen::VectorXd> q(sets), v(sets), a(sets);
    for (int s = 0; s < sets; ++s) {
        q[s] = Eigen::VectorXd::Random(model.nq); v[s] = Eigen::VectorXd::Random(model.nv);
        a[s] = Eigen::VectorXd::Random(model.nv);
    }
    Eigen::VectorXd tau = Eigen::VectorXd::Zero(model.nv);
    double M[ARM_NQ * ARM_NQ], h[ARM_NQ], qdd[ARM_NQ], Y[ARM_NJ * ARM_NP];
    volatile double sink;
    const long N = BENCH_CALLS;
    auto bench = [&](int round, const char *name, auto &&call) {
        auto t0 = std::chrono::steady_clock::now();
        for (long k = 0; k < N; ++k) call(int(k & (sets - 1)));
        auto t1 = std::chrono::steady_clock::now();
        std::printf("%d %s %.3f\n", round, name, std::chrono::duration<double, std::nano>(t1 - t0).count() / N);
    };
    // each of flexarm's kernels right after its Pinocchio peer, round after round: the ratio of
    // a round is measured under one machine load
    for (int r = 0; r < BENCH_ROUNDS; ++r) {
        bench(r, "crba", [&](int s) { crba(model, data, q[s]); sink = data.M(0, 1); });
        bench(r, "flexarm_mass_matrix", [&](int s) { ARM(mass_matrix)(&ARM(params_default), q[s].data(), M); sink = M[1]; });
        bench(r, "nonLinearEffects", [&](int s) { nonLinearEffects(model, data, q[s], v[s]); sink = data.nle[0]; });
        bench(r, "flexarm_bias", [&](int s) { ARM(bias)(&ARM(params_default), q[s].data(), v[s].data(), h); sink = h[0]; });
        bench(r, "rnea", [&](int s) { rnea(model, data, q[s], v[s], a[s]); sink = data.tau[0]; });
        bench(r, "aba", [&](int s) { aba(model, data, q[s], v[s], tau); sink = data.ddq[0]; });
        bench(r, "flexarm_forward_dynamics", [&](int s) { sink = ARM(forward_dynamics)(&ARM(params_default), q[s].data(), v[s].data(), tau.data(), qdd) + qdd[0]; });
        bench(r, "computeJointTorqueRegressor", [&](int s) { computeJointTorqueRegressor(model, data, q[s], v[s], a[s]); sink = data.jointTorqueRegressor(0, 0); });
        bench(r, "flexarm_rigid_regressor", [&](int s) { ARM(rigid_regressor)(&ARM(params_default), q[s].data(), v[s].data(), v[s].data(), a[s].data(), Y); sink = Y[0]; });
    }
    return 0;
}
