// Pinocchio's C++ algorithms against flexarm's emitted C kernels on spatial arms, timed
// alternately in one process (bench/pinocchio_spatial.py): the rigid arms' M, h + g and forward
// dynamics against crba, nonLinearEffects and aba, and the flexible arms' forward dynamics
// beside them.
//
// The arms come in through bench_config.h, which bench/pinocchio_spatial.py writes into the
// build folder (compile with -I that folder and each arm's emitted folder). It includes each
// arm's NAME_model.h and defines
//
//   BENCH_CALLS, BENCH_ROUNDS, BENCH_SETS   calls per timing, rounds of all the timings, sample
//                                  states per arm (a power of two: indexed by a mask)
//   BENCH_RIGID_ARMS(X), BENCH_FLEXIBLE_ARMS(X)   X(prefix, PREFIX) of each arm
//   BENCH_TURNS(X)                 X(prefix, PREFIX) of every arm in its turn in a round (each
//                                  flexible arm right after the rigid arm of its peer aba)
//   bench_NAME_q[][NQ], bench_NAME_qd[][NQ], bench_NAME_tau[][NJ]   each arm's sample states
//   and, for each rigid arm, Pinocchio's model of its URDF joint by joint (as
//   pinocchio.buildModelFromUrdf made it): bench_NAME_parent[] (0 the universe),
//   bench_NAME_joint_type[] (0 RX, 1 RY, 2 RZ, 3 revolute about bench_NAME_axis[][3]),
//   bench_NAME_placement[][12] (the joint's placement in its parent's frame: rotation row-major,
//   translation), bench_NAME_inertia[][10] (mass, centre of mass, inertia about it xx xy yy xz
//   yz zz, in the joint's frame), bench_NAME_armature[], bench_NAME_gravity[3]
//
// Prints "round arm/timing ns-per-call" lines; each of flexarm's kernels is timed right after
// its Pinocchio peer, and each flexible arm's forward dynamics right after its rigid peer's.
// With the argument "check" it times nothing and prints "check arm quantity value" lines: the
// worst difference over the sample states, relative to max(1, |Pinocchio's largest entry|), of
// M - crba, h + g - nonLinearEffects and forward dynamics - aba on each rigid arm, and the
// number of failed forward dynamics of every arm. With the argument "count", run under
// valgrind --tool=callgrind, it times nothing: each timing's calls, once over the BENCH_SETS
// states after a warm-up pass, are bracketed by callgrind's client requests (zero the counters,
// then dump them named "arm/timing"), so that each dump holds the instructions of exactly those
// calls, the same on a loaded machine as on an idle one.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "bench_config.h"

#if defined(__has_include)
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define BENCH_HAVE_CALLGRIND 1
#endif
#endif
#ifndef BENCH_HAVE_CALLGRIND   // no valgrind headers: "count" counts nothing
#define CALLGRIND_ZERO_STATS
#define CALLGRIND_DUMP_STATS_AT(name) ((void)(name))
#endif

using namespace pinocchio;

static volatile double sink;
static bool counting = false;   // "count": callgrind's counters around each timing's calls

template <class F>
static void bench(int round, const std::string &arm, const char *name, F &&call) {
    if (counting) {
        for (int s = 0; s < BENCH_SETS; ++s) call(s);   // the warm-up pass: caches, first-call paths
        const std::string label = arm + "/" + name;   // alive until the dump has read it
        CALLGRIND_ZERO_STATS;
        for (int s = 0; s < BENCH_SETS; ++s) call(s);
        CALLGRIND_DUMP_STATS_AT(label.c_str());
        return;
    }
    const long N = BENCH_CALLS;
    auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < N; ++k) call(int(k & (BENCH_SETS - 1)));
    auto t1 = std::chrono::steady_clock::now();
    std::printf("%d %s/%s %.3f\n", round, arm.c_str(), name,
                std::chrono::duration<double, std::nano>(t1 - t0).count() / N);
}

// the worst of |ours - theirs| / max(1, |theirs|max) over calls
struct Worst {
    double value = 0;
    void add(const double *ours, const Eigen::VectorXd &theirs) {
        double scale = std::max(1.0, theirs.cwiseAbs().maxCoeff()), err = 0;
        for (Eigen::Index i = 0; i < theirs.size(); ++i) err = std::max(err, std::fabs(ours[i] - theirs[i]));
        value = std::max(value, err / scale);
    }
};

struct Samples {
    std::vector<Eigen::VectorXd> q, v, tau;
    template <int NQ, int NJ>
    Samples(const double (&qs)[BENCH_SETS][NQ], const double (&qds)[BENCH_SETS][NQ],
            const double (&taus)[BENCH_SETS][NJ]) {
        for (int s = 0; s < BENCH_SETS; ++s) {
            q.push_back(Eigen::Map<const Eigen::VectorXd>(qs[s], NQ));
            v.push_back(Eigen::Map<const Eigen::VectorXd>(qds[s], NQ));
            tau.push_back(Eigen::Map<const Eigen::VectorXd>(taus[s], NJ));
        }
    }
};

// Pinocchio's model of a rigid arm from bench_config.h's numbers
template <int NJ>
static Model pinocchio_model(const int (&parent)[NJ], const int (&type)[NJ], const double (&axis)[NJ][3],
                             const double (&placement)[NJ][12], const double (&inertia)[NJ][10],
                             const double (&armature)[NJ], const double (&gravity)[3]) {
    Model model;
    for (int j = 0; j < NJ; ++j) {
        const double *X = placement[j], *Y = inertia[j];
        Eigen::Matrix3d R;
        R << X[0], X[1], X[2], X[3], X[4], X[5], X[6], X[7], X[8];
        SE3 where(R, Eigen::Vector3d(X[9], X[10], X[11]));
        std::string name = "joint" + std::to_string(j + 1);
        JointIndex id;
        switch (type[j]) {
        case 0: id = model.addJoint(parent[j], JointModelRX(), where, name); break;
        case 1: id = model.addJoint(parent[j], JointModelRY(), where, name); break;
        case 2: id = model.addJoint(parent[j], JointModelRZ(), where, name); break;
        default:
            id = model.addJoint(parent[j], JointModelRevoluteUnaligned(Eigen::Vector3d(axis[j][0], axis[j][1], axis[j][2])),
                                where, name);
        }
        Eigen::Matrix3d I;
        I << Y[4], Y[5], Y[7], Y[5], Y[6], Y[8], Y[7], Y[8], Y[9];
        model.appendBodyToJoint(id, Inertia(Y[0], Eigen::Vector3d(Y[1], Y[2], Y[3]), I), SE3::Identity());
    }
    model.armature = Eigen::Map<const Eigen::VectorXd>(armature, NJ);
    model.gravity.linear(Eigen::Vector3d(gravity[0], gravity[1], gravity[2]));
    return model;
}

// one rigid arm: Pinocchio's model and flexarm's kernels of it
template <class P, int NQ, int NJ, void (*MASS)(const P *, const double *, double *),
          void (*BIAS)(const P *, const double *, const double *, double *),
          void (*GRAVITY)(const P *, const double *, double *),
          int (*FD)(const P *, const double *, const double *, const double *, double *)>
struct Rigid {
    std::string name;
    const P *p;
    Model model;
    Data data;
    Samples x;
    double M[NQ * NQ], h[NQ], g[NQ], qdd[NQ];
    Rigid(const char *name, const P *p, Model model, Samples x)
        : name(name), p(p), model(std::move(model)), data(this->model), x(std::move(x)) {}

    void round(int r) {
        bench(r, name, "crba", [&](int s) { crba(model, data, x.q[s]); sink = data.M(0, 1); });
        bench(r, name, "flexarm_mass_matrix", [&](int s) { MASS(p, x.q[s].data(), M); sink = M[1]; });
        bench(r, name, "nonLinearEffects", [&](int s) { nonLinearEffects(model, data, x.q[s], x.v[s]); sink = data.nle[0]; });
        bench(r, name, "flexarm_bias+gravity", [&](int s) {
            BIAS(p, x.q[s].data(), x.v[s].data(), h); GRAVITY(p, x.q[s].data(), g); sink = h[0] + g[0]; });
        bench(r, name, "flexarm_bias", [&](int s) { BIAS(p, x.q[s].data(), x.v[s].data(), h); sink = h[0]; });
        bench(r, name, "aba", [&](int s) { aba(model, data, x.q[s], x.v[s], x.tau[s]); sink = data.ddq[0]; });
        bench(r, name, "flexarm_forward_dynamics", [&](int s) {
            sink = FD(p, x.q[s].data(), x.v[s].data(), x.tau[s].data(), qdd) + qdd[0]; });
    }

    void check() {
        Worst m, nle, fd;
        int failures = 0;
        for (int s = 0; s < BENCH_SETS; ++s) {
            crba(model, data, x.q[s]);
            Eigen::MatrixXd Mp = data.M.triangularView<Eigen::Upper>();
            Mp.triangularView<Eigen::StrictlyLower>() = Mp.transpose();
            MASS(p, x.q[s].data(), M);
            Eigen::Matrix<double, NQ, NQ, Eigen::RowMajor> Mr = Mp;   // flexarm's M is row-major
            m.add(M, Eigen::Map<Eigen::VectorXd>(Mr.data(), NQ * NQ));
            nonLinearEffects(model, data, x.q[s], x.v[s]);
            BIAS(p, x.q[s].data(), x.v[s].data(), h);
            GRAVITY(p, x.q[s].data(), g);
            for (int i = 0; i < NQ; ++i) h[i] += g[i];
            nle.add(h, data.nle);
            aba(model, data, x.q[s], x.v[s], x.tau[s]);
            failures += FD(p, x.q[s].data(), x.v[s].data(), x.tau[s].data(), qdd) != 0;
            fd.add(qdd, data.ddq);
        }
        std::printf("check %s mass_matrix %.3e\ncheck %s bias+gravity %.3e\ncheck %s forward_dynamics %.3e\n"
                    "check %s forward_dynamics_failures %d\n", name.c_str(), m.value, name.c_str(), nle.value,
                    name.c_str(), fd.value, name.c_str(), failures);
    }
};

// one flexible arm: flexarm's forward dynamics alone
template <class P, int NQ, int NJ, int (*FD)(const P *, const double *, const double *, const double *, double *)>
struct Flexible {
    std::string name;
    const P *p;
    Samples x;
    double qdd[NQ];
    Flexible(const char *name, const P *p, Samples x) : name(name), p(p), x(std::move(x)) {}

    void round(int r) {
        bench(r, name, "flexarm_forward_dynamics", [&](int s) {
            sink = FD(p, x.q[s].data(), x.v[s].data(), x.tau[s].data(), qdd) + qdd[0]; });
    }

    void check() {
        int failures = 0;
        for (int s = 0; s < BENCH_SETS; ++s)
            failures += FD(p, x.q[s].data(), x.v[s].data(), x.tau[s].data(), qdd) != 0;
        std::printf("check %s forward_dynamics_failures %d\n", name.c_str(), failures);
    }
};

#define RIGID(arm, ARM)                                                                               \
    Rigid<arm##_params, ARM##_NQ, ARM##_NJ, arm##_mass_matrix, arm##_bias, arm##_gravity, arm##_forward_dynamics> \
        arm(#arm, &arm##_params_default,                                                             \
            pinocchio_model(bench_##arm##_parent, bench_##arm##_joint_type, bench_##arm##_axis,      \
                            bench_##arm##_placement, bench_##arm##_inertia, bench_##arm##_armature,  \
                            bench_##arm##_gravity),                                                  \
            Samples(bench_##arm##_q, bench_##arm##_qd, bench_##arm##_tau));                          \
    static_assert(ARM##_NQ == ARM##_NJ, #arm " is not rigid");
#define FLEXIBLE(arm, ARM)                                                                            \
    Flexible<arm##_params, ARM##_NQ, ARM##_NJ, arm##_forward_dynamics> arm(                          \
        #arm, &arm##_params_default, Samples(bench_##arm##_q, bench_##arm##_qd, bench_##arm##_tau));
#define ROUND(arm, ARM) arm.round(r);
#define CHECK(arm, ARM) arm.check();

int main(int argc, char **argv) {
    BENCH_RIGID_ARMS(RIGID)
    BENCH_FLEXIBLE_ARMS(FLEXIBLE)
    if (argc > 1 && std::strcmp(argv[1], "check") == 0) {
        BENCH_RIGID_ARMS(CHECK)
        BENCH_FLEXIBLE_ARMS(CHECK)
        return 0;
    }
    if (argc > 1 && std::strcmp(argv[1], "count") == 0) {
        counting = true;
        int r = 0;
        BENCH_TURNS(ROUND)
        return 0;
    }
    // round after round, every arm in turn: the ratios of a round are measured under one load
    for (int r = 0; r < BENCH_ROUNDS; ++r) {
        BENCH_TURNS(ROUND)
    }
    return 0;
}
