/* flexarm C runtime: the core of an FMU of an arm (`flexarm fmu`), the same for FMI 2.0 and 3.0
   and for both kinds: every variable is a double in one table indexed by its value reference,
   and this file keeps the rules of the standard (which variable may be set in which phase), the
   arm's model (Model Exchange: the plant's derivatives and outputs) and the closed loop
   (Co-Simulation: flexarm_simulate.c's periods, stepped in doStep). flexarm_fmi2.c and
   flexarm_fmi3.c put the standard's function names on it.

   Bound by the including fmu.c (templates/fmu.c.jinja), which defines
     FMU_CS                   1: Co-Simulation of the closed loop, 0: Model Exchange of the plant
     FMU_SPATIAL              1: a spatial arm (its pose a transform), 0: a planar one
     FMU_NVARS                variables; value reference = index in fmu_start and fmu_kind
     FMU_VR_<block>           each block's first value reference (below)
     FMU_NBEAM                beam outputs (tip deflections, then gauge readings)
     FMU_INSTANTIATION_TOKEN  the model description's GUID / instantiationToken
     FMU_MODEL_NAME           its modelIdentifier, a string
     FMU_ARM(name), FMU_ARM_MACRO(name)  the arm's emitted names (NAME_name, NAME_NAME)
   and the tables
     static const double fmu_start[FMU_NVARS]            start values
     static const unsigned char fmu_kind[FMU_NVARS]     FMU_KIND_* of each
     static const char *const fmu_names[FMU_NVARS]      their names, for messages
     static const double fmu_beam_map[]                  beam outputs = map q_e (NBEAM x NE1)
     static const double fmu_nominal[]                   Model Exchange: each state's nominal
     static void fmu_runtime(const double *v, NAME_params *p)   NR runtime values -> the struct
   and for Co-Simulation the scenario's numbers: FMU_MODE, FMU_ADAPTIVE (Lambda and Gamma are
   parameters), FMU_NALPHA, FMU_NT, FMU_MOVES, FMU_TRAJECTORY_KIND, FMU_DT, FMU_SUBSTEPS,
   FMU_INTEGRATOR, FMU_REALISTIC, FMU_ENCODER_STEP, FMU_CUTOFF_HZ, fmu_adapt[NP], fmu_from_zero[NP],
   fmu_null_damping[NJ]; what its start values give, as `flexarm simulate` computes them:
   fmu_alpha0[NP] (the known rigid parameters), fmu_trajectory_start[NJ3], fmu_trajectory_end[NJ3]
   and the start state fmu_x0[2 NQ]; its payload events fmu_events[FMU_NEVENTS] (FMU_NR runtime
   values each); its gauge noise fmu_noise, FMU_NOISE_PERIODS samples of it (0: none); the lqg
   law's schedule, FMU_LQG_ENTRIES entries (0 for the paper's laws) of fmu_lqg_theta, fmu_lqg_K,
   fmu_lqg_L and fmu_lqg_A (control_params' layout); and the trajectory's input shaper,
   FMU_SHAPER_IMPULSES impulses (0: unshaped) of fmu_shaper_amplitude and fmu_shaper_time.
   Nothing here allocates: the instance is the wrapper's. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "flexarm_linalg.h"
#include "flexarm_so3.h"

#define FMU_NQ FMU_ARM_MACRO(NQ)
#define FMU_NJ FMU_ARM_MACRO(NJ)
#define FMU_NE FMU_ARM_MACRO(NE)
#define FMU_NE1 (FMU_NE > 0 ? FMU_NE : 1)
#define FMU_NPOSE_VALUES (FMU_SPATIAL ? 16 : 3) /* a pose: (x, y, phi) or the 4 x 4 transform */
#define FMU_NV (FMU_SPATIAL ? 6 : 3) /* task coordinates of a pose */

/* what may set a variable, and when (FMI 2.0 section 3.2.3 / 4.2.4, FMI 3.0 2.3.1) */
#define FMU_KIND_FIXED 0 /* a fixed parameter: before initialisation ends */
#define FMU_KIND_TUNABLE 1 /* a tunable parameter: also in Event Mode (ME) or Step Mode (CS) */
#define FMU_KIND_STATE 2 /* a continuous state (ME): start value, before initialisation ends */
#define FMU_KIND_INPUT 3 /* an input: whenever the instance runs */
#define FMU_KIND_COMPUTED 4 /* an output or a derivative: never */

/* the phases of an instance; ME: EVENT and CONTINUOUS, CS: STEP after initialisation */
enum {
    FMU_INSTANTIATED,
    FMU_INITIALIZATION,
    FMU_EVENT,
    FMU_CONTINUOUS,
    FMU_STEP,
    FMU_TERMINATED,
    FMU_FAILED
};

/* the status of a core function: as the standard's fmiOK, fmiWarning, fmiDiscard, fmiError */
#define FMU_OK 0
#define FMU_DISCARD 2
#define FMU_ERROR 3

typedef void (*fmu_logger)(void *wrapper, int status, const char *category, const char *message);

typedef struct {
    double v[FMU_NVARS];
    double time;
    double stop_time;
    int stop_defined;
    int phase;
    int stale; /* ME: the derivatives and outputs are not those of v */
    int logging; /* debug logging on: the info messages too */
    fmu_logger log; /* the wrapper's, which calls the importer's */
    void *wrapper; /* its context */
    char name[128]; /* the instance's name, for messages */
    FMU_ARM(params) plant; /* the runtime parameters of v, unpacked */
#if FMU_CS
    FMU_ARM(control_params) control;
    FMU_ARM(trajectory) trajectory;
    FMU_ARM(sim_sensing) sensing;
    FMU_ARM(sim_state) sim;
    double x[2 * FMU_NQ]; /* the plant's state at the current communication point */
    double tau[FMU_NJ]; /* the torque of the current control period */
    double row[SIM_LOG_WIDTH]; /* the current period's log row */
    long period; /* the current control period: time = period dt */
#endif
} fmu_instance;

static const char *const fmu_phase_names[] = {
    "the instantiated state", "initialization mode", "event mode",
    "continuous-time mode",   "step mode",           "the terminated state",
    "the error state"
};

static void fmu_error(fmu_instance *c, const char *message)
{
    if (c->log) {
        c->log(c->wrapper, FMU_ERROR, "logStatusError", message);
    }
}

static void fmu_info(fmu_instance *c, const char *message)
{
    if (c->log && c->logging) {
        c->log(c->wrapper, FMU_OK, "logEvents", message);
    }
}

/* The instance as instantiated: every variable at its start value. */
static void fmu_reset(fmu_instance *c)
{
    memcpy(c->v, fmu_start, sizeof c->v);
    c->time = 0;
    c->stop_time = 0;
    c->stop_defined = 0;
    c->phase = FMU_INSTANTIATED;
    c->stale = 1;
}

static void fmu_init_instance(fmu_instance *c, const char *name, fmu_logger log, void *wrapper,
                              int logging)
{
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->log = log;
    c->wrapper = wrapper;
    c->logging = logging;
    fmu_reset(c);
}

/* Refuse a call in a phase it is not allowed in (FMU_ERROR with a message naming both). */
static int fmu_phase_check(fmu_instance *c, const char *function, int allowed)
{
    char message[256];
    if (allowed & (1 << c->phase)) {
        return FMU_OK;
    }
    snprintf(message, sizeof message, "%s is not allowed in %s", function,
             fmu_phase_names[c->phase]);
    fmu_error(c, message);
    return FMU_ERROR;
}

#define FMU_IN(phase) (1 << (phase))
#define FMU_RUNNING                                                                                \
    (FMU_IN(FMU_INSTANTIATED) | FMU_IN(FMU_INITIALIZATION) | FMU_IN(FMU_EVENT)                     \
     | FMU_IN(FMU_CONTINUOUS) | FMU_IN(FMU_STEP))
#define FMU_ANY (FMU_RUNNING | FMU_IN(FMU_TERMINATED) | FMU_IN(FMU_FAILED))

/* Whether a variable of `kind` may be set in the instance's phase. */
static int fmu_settable(const fmu_instance *c, int kind)
{
    int before_start = c->phase == FMU_INSTANTIATED || c->phase == FMU_INITIALIZATION;
    switch (kind) {
    case FMU_KIND_FIXED:
    case FMU_KIND_STATE:
        return before_start;
    case FMU_KIND_TUNABLE:
        return before_start || c->phase == FMU_EVENT || c->phase == FMU_STEP;
    case FMU_KIND_INPUT:
        return c->phase != FMU_TERMINATED && c->phase != FMU_FAILED;
    default:
        return 0;
    }
}

static const char *fmu_kind_words(int kind)
{
    switch (kind) {
    case FMU_KIND_FIXED:
        return "a fixed parameter";
    case FMU_KIND_TUNABLE:
        return "a tunable parameter";
    case FMU_KIND_STATE:
        return "a continuous state (its start value)";
    case FMU_KIND_INPUT:
        return "an input";
    default:
        return "an output or a derivative, which the FMU computes";
    }
}

static int fmu_check_references(fmu_instance *c, const char *function, const unsigned int *vr,
                                size_t n)
{
    char message[256];
    size_t i;
    if (n > 0 && !vr) {
        snprintf(message, sizeof message, "%s: the value references are a null pointer", function);
        fmu_error(c, message);
        return FMU_ERROR;
    }
    for (i = 0; i < n; ++i) {
        if (vr[i] >= FMU_NVARS) {
            snprintf(message, sizeof message,
                     "%s: value reference %u is not a variable of this FMU (0 to %d)", function,
                     vr[i], FMU_NVARS - 1);
            fmu_error(c, message);
            return FMU_ERROR;
        }
    }
    return FMU_OK;
}

/* Set variables (fmi2SetReal, fmi3SetFloat64): each checked for its kind, the phase and a finite
   value before any is written, so that a refused call changes nothing. */
static int fmu_set(fmu_instance *c, const char *function, const unsigned int *vr, size_t n,
                   const double *value)
{
    char message[256];
    size_t i;
    if (fmu_phase_check(c, function, FMU_RUNNING) != FMU_OK
        || fmu_check_references(c, function, vr, n) != FMU_OK) {
        return FMU_ERROR;
    }
    if (n > 0 && !value) {
        snprintf(message, sizeof message, "%s: the values are a null pointer", function);
        fmu_error(c, message);
        return FMU_ERROR;
    }
    for (i = 0; i < n; ++i) {
        int kind = fmu_kind[vr[i]];
        if (!fmu_settable(c, kind)) {
            snprintf(message, sizeof message,
                     "%s: %s (value reference %u) is %s and cannot be set in %s", function,
                     fmu_names[vr[i]], vr[i], fmu_kind_words(kind), fmu_phase_names[c->phase]);
            fmu_error(c, message);
            return FMU_ERROR;
        }
        if (!isfinite(value[i])) {
            snprintf(message, sizeof message,
                     "%s: %s (value reference %u) is given a non-finite value (NaN or infinity); "
                     "nothing was set",
                     function, fmu_names[vr[i]], vr[i]);
            fmu_error(c, message);
            return FMU_ERROR;
        }
    }
    for (i = 0; i < n; ++i) {
        c->v[vr[i]] = value[i];
    }
    c->stale = 1;
    return FMU_OK;
}

/* The beam outputs of elastic coordinates q_e: tip deflections and gauge readings. */
static void fmu_beam_outputs(fmu_instance *c, const double *q_e)
{
    int i, j;
    for (i = 0; i < FMU_NBEAM; ++i) {
        double sum = 0;
        for (j = 0; j < FMU_NE; ++j) {
            sum += fmu_beam_map[i * FMU_NE1 + j] * q_e[j];
        }
        c->v[FMU_VR_BEAM + i] = sum;
    }
}

/* A pose as the outputs' task coordinates: (x, y, phi), or (p, the rotation vector of R). */
static void fmu_pose_coordinates(const double pose[FMU_NPOSE_VALUES], double *out)
{
#if FMU_SPATIAL
    flexarm_transform_coordinates(pose, out);
#else
    int i;
    for (i = 0; i < 3; ++i) {
        out[i] = pose[i];
    }
#endif
}

/* The joint and tip outputs of the plant state x = (q, qd). */
static void fmu_state_outputs(fmu_instance *c, const double *x)
{
    double pose[FMU_NPOSE_VALUES];
    int i;
    for (i = 0; i < FMU_NJ; ++i) {
        c->v[FMU_VR_THETA + i] = x[i];
        c->v[FMU_VR_THETADOT + i] = x[FMU_NQ + i];
    }
#if FMU_SPATIAL
    FMU_ARM(tip_transform)(&c->plant, x, pose);
#else
    FMU_ARM(tip_pose)(&c->plant, x, pose);
#endif
    fmu_pose_coordinates(pose, c->v + FMU_VR_POSE);
    fmu_beam_outputs(c, x + FMU_NJ);
}

#if !FMU_CS
static const char *fmu_model_status_words(int status)
{
    switch (status) {
    case FMU_ARM_MACRO(ERR_NONFINITE_INPUT):
        return "a runtime parameter, state or input is NaN or infinite";
    case FMU_ARM_MACRO(ERR_NOT_POSITIVE_DEFINITE):
        return "the mass matrix is not positive definite (payload parameters that no body has, "
               "or a state far from any the arm reaches)";
    case FMU_ARM_MACRO(ERR_NONFINITE_RESULT):
        return "the accelerations came out NaN or infinite";
    default:
        return "unknown status";
    }
}

/* Model Exchange: the states are v[Q..] and v[QD..]; the derivatives (qd, qdd) and the outputs
   from them, the inputs and the parameters, recomputed when anything changed. */
static int fmu_compute(fmu_instance *c, const char *function)
{
    char message[320];
    const double *x = c->v + FMU_VR_Q; /* (q, qd): the two blocks are adjacent */
    int status;
    if (!c->stale) {
        return FMU_OK;
    }
    fmu_runtime(c->v + FMU_VR_PLANT, &c->plant);
    status =
        FMU_ARM(forward_dynamics)(&c->plant, x, x + FMU_NQ, c->v + FMU_VR_TAU, c->v + FMU_VR_QDD);
    if (status != FMU_ARM_MACRO(OK)) {
        snprintf(message, sizeof message, "%s at t = %.17g s: the forward dynamics failed: %s",
                 function, c->time, fmu_model_status_words(status));
        fmu_error(c, message);
        return FMU_ERROR;
    }
    fmu_state_outputs(c, x);
    c->stale = 0;
    return FMU_OK;
}
#else
/* The elastic coordinates of the arm at rest at joint angles theta under the runtime values p,
   q_e = -K_ee^-1 g_e(theta, 0) (zero without gravity), into q (its joints theta). */
static int fmu_resting(const FMU_ARM(params) * p, const double *theta, double q[FMU_NQ])
{
    double g[FMU_NQ], K[FMU_NQ * FMU_NQ], K_ee[FMU_NE1 * FMU_NE1], rhs[FMU_NE1], work[FMU_NE1];
    int perm[FMU_NE1], i, j;
    for (i = 0; i < FMU_NQ; ++i) {
        q[i] = i < FMU_NJ ? theta[i] : 0;
    }
    if (FMU_NE == 0) {
        return FMU_OK;
    }
    FMU_ARM(gravity)(p, q, g);
    FMU_ARM(stiffness)(p, K);
    for (i = 0; i < FMU_NE; ++i) {
        rhs[i] = -g[FMU_NJ + i];
        for (j = 0; j < FMU_NE; ++j) {
            K_ee[i * FMU_NE + j] = K[(FMU_NJ + i) * FMU_NQ + FMU_NJ + j];
        }
    }
    if (flexarm_lu(FMU_NE, K_ee, perm, 0) != FLEXARM_OK) {
        return FMU_ERROR;
    }
    flexarm_lu_solve(FMU_NE, K_ee, perm, rhs, q + FMU_NJ, work);
    return FMU_OK;
}

/* Co-Simulation: the closed loop at the communication point of control period c->period: its
   sample (sense, desired point, control step, log row) and the outputs from it. */
static int fmu_sample(fmu_instance *c, const char *function)
{
    char message[320];
    const double *noise = FMU_NOISE_PERIODS > 0 ? fmu_noise + c->period * SIM_READINGS : 0;
    int i, status = sim_sample(&c->control, &c->trajectory, &c->sensing, &c->sim, c->period, c->x,
                               noise, c->row, c->tau);
    if (status != 0) {
        snprintf(message, sizeof message, "%s: the controller stopped at t = %.17g s: %s", function,
                 (double)c->period * FMU_DT, FMU_ARM(status_string)(status));
        fmu_error(c, message);
        return FMU_ERROR;
    }
    fmu_state_outputs(c, c->x);
    for (i = 0; i < FMU_NV; ++i) {
        c->v[FMU_VR_POSE_D + i] = c->row[SIM_COL_RHO_D + i];
    }
    for (i = 0; i < FMU_NJ; ++i) {
        c->v[FMU_VR_TAU + i] = c->tau[i];
    }
    for (i = 0; i < FMU_NALPHA; ++i) {
        c->v[FMU_VR_ALPHA + i] = c->row[SIM_COL_ALPHA_HAT + i];
    }
    return FMU_OK;
}

/* The controller's gains of v (the tunable ones: read again before every step). */
static void fmu_gains(fmu_instance *c)
{
    int i;
    for (i = 0; i < FMU_NT * FMU_NT; ++i) {
        c->control.Kp[i] = c->v[FMU_VR_KP + i];
        c->control.Kd[i] = c->v[FMU_VR_KD + i];
#if FMU_ADAPTIVE
        c->control.Lambda[i] = c->v[FMU_VR_LAMBDA + i];
#endif
    }
    c->control.mu = c->v[FMU_VR_MU];
#if FMU_ADAPTIVE
    for (i = 0; i < FMU_ARM_MACRO(NP); ++i) {
        c->control.Gamma[i] = c->v[FMU_VR_GAMMA + i];
    }
#endif
}

/* Whether the n variables from value reference vr hold their start values. */
static int fmu_at_start(const fmu_instance *c, int vr, int n)
{
    return n == 0 || memcmp(c->v + vr, fmu_start + vr, (size_t)n * sizeof(double)) == 0;
}

/* The scenario's payload events due at the current period, applied before its sample as
   `flexarm simulate` applies them: the plant's runtime values (and the parameters that show
   them), and where the controller is told its own and its known rigid parameters, and mu. */
static void fmu_apply_events(fmu_instance *c)
{
    int e, i;
    for (e = 0; e < FMU_NEVENTS; ++e) {
        const fmu_event *event = &fmu_events[e];
        if (event->step != c->period) {
            continue;
        }
        for (i = 0; i < FMU_NR; ++i) {
            c->v[FMU_VR_PLANT + i] = event->plant[i];
        }
        fmu_runtime(c->v + FMU_VR_PLANT, &c->plant);
        if (event->told) {
            for (i = 0; i < FMU_NR; ++i) {
                c->v[FMU_VR_MODEL + i] = event->model[i];
            }
            fmu_runtime(c->v + FMU_VR_MODEL, &c->control.model);
            for (i = 0; i < FMU_ARM_MACRO(NP); ++i) {
                c->control.alpha0[i] = event->alpha0[i];
            }
        }
        if (event->switch_mu) {
            c->v[FMU_VR_MU] = event->mu;
            c->control.mu = event->mu;
        }
    }
}

/* A trajectory end point from joint angles: the angles themselves (joint quintic), or the task
   coordinates of the tip of the arm resting there under the controller's runtime values. */
static int fmu_end_point(fmu_instance *c, const double *theta, double *point)
{
    double q[FMU_NQ], pose[FMU_NPOSE_VALUES];
    int i;
    for (i = 0; i < FMU_ARM_MACRO(NJ3); ++i) {
        point[i] = 0;
    }
    if (FMU_TRAJECTORY_KIND == FLEXARM_TRAJ_JOINT_QUINTIC) {
        for (i = 0; i < FMU_NJ; ++i) {
            point[i] = theta[i];
        }
        return FMU_OK;
    }
    if (fmu_resting(&c->control.model, theta, q) != FMU_OK) {
        return FMU_ERROR;
    }
#if FMU_SPATIAL
    FMU_ARM(tip_transform)(&c->control.model, q, pose);
#else
    FMU_ARM(tip_pose)(&c->control.model, q, pose);
#endif
    fmu_pose_coordinates(pose, point);
    return FMU_OK;
}

/* The closed loop set up from the parameters at the end of initialisation, and its first sample. */
static int fmu_start_loop(fmu_instance *c, const char *function)
{
    char message[320];
    int i, status;
    snprintf(message, sizeof message,
             "%s: the stiffness matrix of the elastic coordinates is singular: no resting "
             "deflection",
             function);
    fmu_runtime(c->v + FMU_VR_PLANT, &c->plant);
    FMU_ARM(control_default_params)(&c->control);
    c->control.mode = FMU_MODE;
    c->control.dt = FMU_DT;
    fmu_runtime(c->v + FMU_VR_MODEL, &c->control.model);
    /* the known parameters of the controller's runtime values: the scenario's own (computed as
       `flexarm simulate` computes them, to the last bit) unless they were set otherwise */
    if (fmu_at_start(c, FMU_VR_MODEL, FMU_NR)) {
        memcpy(c->control.alpha0, fmu_alpha0, sizeof c->control.alpha0);
    } else {
        FMU_ARM(rigid_parameters)(&c->control.model, c->control.alpha0);
    }
    for (i = 0; i < FMU_ARM_MACRO(NP); ++i) {
        c->control.adapt[i] = fmu_adapt[i];
        if (fmu_from_zero[i]) {
            c->control.alpha0[i] = 0;
        }
    }
    for (i = 0; i < FMU_NJ; ++i) {
        c->control.Kn[i] = fmu_null_damping[i];
    }
    fmu_gains(c);
    c->control.lqg_entries = FMU_LQG_ENTRIES;
    memcpy(c->control.lqg_theta, fmu_lqg_theta, sizeof c->control.lqg_theta);
    memcpy(c->control.lqg_K, fmu_lqg_K, sizeof c->control.lqg_K);
    memcpy(c->control.lqg_L, fmu_lqg_L, sizeof c->control.lqg_L);
    memcpy(c->control.lqg_A, fmu_lqg_A, sizeof c->control.lqg_A);
    c->trajectory.kind = FMU_TRAJECTORY_KIND;
    c->trajectory.moves = FMU_MOVES;
    c->trajectory.move_time = c->v[FMU_VR_MOVE_TIME];
    c->trajectory.rest_time = c->v[FMU_VR_REST_TIME];
    c->trajectory.shaper_impulses = FMU_SHAPER_IMPULSES;
    memcpy(c->trajectory.shaper_amplitude, fmu_shaper_amplitude,
           sizeof c->trajectory.shaper_amplitude);
    memcpy(c->trajectory.shaper_time, fmu_shaper_time, sizeof c->trajectory.shaper_time);
    /* where the parameters they come from keep their start values: the scenario's own end
       points and start state, as `flexarm simulate` computes them (to the last bit: a
       quantising encoder would round a count differently), else computed here */
    if (fmu_at_start(c, FMU_VR_START, 2 * FMU_NJ) && fmu_at_start(c, FMU_VR_MODEL, FMU_NR)) {
        memcpy(c->trajectory.start, fmu_trajectory_start, sizeof c->trajectory.start);
        memcpy(c->trajectory.end, fmu_trajectory_end, sizeof c->trajectory.end);
    } else if (fmu_end_point(c, c->v + FMU_VR_START, c->trajectory.start) != FMU_OK
               || fmu_end_point(c, c->v + FMU_VR_END, c->trajectory.end) != FMU_OK) {
        fmu_error(c, message);
        return FMU_ERROR;
    }
    if (fmu_at_start(c, FMU_VR_START, FMU_NJ) && fmu_at_start(c, FMU_VR_PLANT, FMU_NR)) {
        memcpy(c->x, fmu_x0, sizeof c->x);
    } else if (fmu_resting(&c->plant, c->v + FMU_VR_START, c->x) != FMU_OK) {
        fmu_error(c, message);
        return FMU_ERROR;
    }
    for (i = 0; i < FMU_NQ; ++i) {
        c->x[FMU_NQ + i] = 0;
    }
    c->sensing.realistic = FMU_REALISTIC;
    c->sensing.encoder_step = FMU_ENCODER_STEP;
    c->sensing.cutoff_hz = FMU_CUTOFF_HZ;
    c->period = 0;
    fmu_apply_events(c);
    status = FMU_ARM(simulate_init)(&c->control, &c->sensing, c->x, &c->sim);
    if (status != 0) {
        snprintf(message, sizeof message, "%s: the controller refused its parameters: %s", function,
                 FMU_ARM(status_string)(status));
        fmu_error(c, message);
        return FMU_ERROR;
    }
    return fmu_sample(c, function);
}

/* doStep: the closed loop from the current communication point over h, a whole number of control
   periods, each the plant advanced under the period's torque and the next period sampled. */
static int fmu_do_step(fmu_instance *c, const char *function, double t, double h)
{
    char message[320];
    double periods = h / FMU_DT;
    long n = (long)floor(periods + 0.5), k;
    int status;
    if (fmu_phase_check(c, function, FMU_IN(FMU_STEP)) != FMU_OK) {
        return FMU_ERROR;
    }
    if (!isfinite(t) || !isfinite(h) || fabs(t - c->time) > 1e-9 * fmax(1.0, fabs(c->time))) {
        snprintf(message, sizeof message,
                 "%s: the communication point %.17g s is not the instance's time %.17g s", function,
                 t, c->time);
        fmu_error(c, message);
        return FMU_ERROR;
    }
    if (!(h > 0) || n < 1 || fabs(periods - (double)n) > 1e-9 * fmax(1.0, periods)) {
        snprintf(message, sizeof message,
                 "%s: the step %.17g s is not a whole number of the controller's periods of "
                 "%.17g s",
                 function, h, FMU_DT);
        fmu_error(c, message);
        return FMU_ERROR;
    }
    if (c->stop_defined && (double)(c->period + n) * FMU_DT > c->stop_time + 1e-9 * FMU_DT) {
        snprintf(message, sizeof message,
                 "%s: a step from %.17g s to %.17g s passes the stop time %.17g s", function, t,
                 t + h, c->stop_time);
        fmu_error(c, message);
        return FMU_ERROR;
    }
    if (FMU_NOISE_PERIODS > 0 && c->period + n >= FMU_NOISE_PERIODS) {
        snprintf(message, sizeof message,
                 "%s: a step to %.17g s passes the scenario's recorded gauge noise, which covers "
                 "%.17g s",
                 function, t + h, (double)(FMU_NOISE_PERIODS - 1) * FMU_DT);
        fmu_error(c, message);
        return FMU_ERROR;
    }
    fmu_runtime(c->v + FMU_VR_PLANT, &c->plant);
    fmu_gains(c);
    for (k = 0; k < n; ++k) {
        if ((status = sim_advance(&c->control, &c->plant, c->period, FMU_SUBSTEPS, FMU_INTEGRATOR,
                                  c->x, c->tau))
            != 0) {
            snprintf(message, sizeof message, "%s: the plant failed at t = %.17g s: %s", function,
                     (double)c->period * FMU_DT, FMU_ARM(status_string)(status));
            fmu_error(c, message);
            c->phase = FMU_FAILED;
            return FMU_ERROR;
        }
        c->period += 1;
        c->time = (double)c->period * FMU_DT;
        fmu_apply_events(c);
        if (fmu_sample(c, function) != FMU_OK) {
            c->phase = FMU_FAILED;
            return FMU_ERROR;
        }
    }
    snprintf(message, sizeof message, "%s: at t = %.17g s after %ld control periods", function,
             c->time, n);
    fmu_info(c, message);
    return FMU_OK;
}
#endif

/* setupExperiment / enterInitializationMode's times. */
static int fmu_setup_experiment(fmu_instance *c, const char *function, double start_time,
                                int stop_defined, double stop_time)
{
    char message[256];
    if (fmu_phase_check(c, function, FMU_IN(FMU_INSTANTIATED)) != FMU_OK) {
        return FMU_ERROR;
    }
    if (!isfinite(start_time)
        || (stop_defined && !(isfinite(stop_time) && stop_time >= start_time))) {
        snprintf(message, sizeof message,
                 "%s: start time %.17g s and stop time %.17g s are not finite, in that order",
                 function, start_time, stop_time);
        fmu_error(c, message);
        return FMU_ERROR;
    }
#if FMU_CS
    if (start_time != 0) {
        snprintf(message, sizeof message,
                 "%s: the closed loop's scenario starts at t = 0, not at %.17g s", function,
                 start_time);
        fmu_error(c, message);
        return FMU_ERROR;
    }
#endif
    c->time = start_time;
    c->stop_defined = stop_defined;
    c->stop_time = stop_time;
    return FMU_OK;
}

static int fmu_enter_initialization(fmu_instance *c, const char *function)
{
    if (fmu_phase_check(c, function, FMU_IN(FMU_INSTANTIATED)) != FMU_OK) {
        return FMU_ERROR;
    }
    c->phase = FMU_INITIALIZATION;
    return FMU_OK;
}

/* The end of initialisation: ME into Event Mode, CS into Step Mode with the loop's first sample. */
static int fmu_exit_initialization(fmu_instance *c, const char *function)
{
    char message[256];
    if (fmu_phase_check(c, function, FMU_IN(FMU_INITIALIZATION)) != FMU_OK) {
        return FMU_ERROR;
    }
    snprintf(message, sizeof message, "%s: %s %s at t = %.17g s", function, FMU_MODEL_NAME,
             FMU_CS ? "closed loop" : "plant", c->time);
    fmu_info(c, message);
#if FMU_CS
    if (fmu_start_loop(c, function) != FMU_OK) {
        c->phase = FMU_FAILED;
        return FMU_ERROR;
    }
    c->phase = FMU_STEP;
#else
    c->stale = 1;
    if (fmu_compute(c, function) != FMU_OK) {
        c->phase = FMU_FAILED;
        return FMU_ERROR;
    }
    c->phase = FMU_EVENT;
#endif
    return FMU_OK;
}

/* Get variables (fmi2GetReal, fmi3GetFloat64). ME: the derivatives and outputs brought up to
   date first. */
static int fmu_get(fmu_instance *c, const char *function, const unsigned int *vr, size_t n,
                   double *value)
{
    char message[256];
    size_t i;
    if (fmu_phase_check(c, function, FMU_ANY) != FMU_OK
        || fmu_check_references(c, function, vr, n) != FMU_OK) {
        return FMU_ERROR;
    }
    if (n > 0 && !value) {
        snprintf(message, sizeof message, "%s: the values are a null pointer", function);
        fmu_error(c, message);
        return FMU_ERROR;
    }
#if !FMU_CS
    if ((c->phase == FMU_INITIALIZATION || c->phase == FMU_EVENT || c->phase == FMU_CONTINUOUS)
        && fmu_compute(c, function) != FMU_OK) {
        return FMU_ERROR;
    }
#endif
    c->v[FMU_VR_TIME] = c->time;
    for (i = 0; i < n; ++i) {
        value[i] = c->v[vr[i]];
    }
    return FMU_OK;
}

#if !FMU_CS
#define FMU_NSTATES (2 * FMU_NQ)

static int fmu_check_size(fmu_instance *c, const char *function, const void *array, size_t n,
                          size_t expected, const char *what)
{
    char message[256];
    if (n != expected || (n > 0 && !array)) {
        snprintf(message, sizeof message, "%s: %zu %s given, the FMU has %zu", function, n, what,
                 expected);
        fmu_error(c, message);
        return FMU_ERROR;
    }
    return FMU_OK;
}

static int fmu_set_time(fmu_instance *c, const char *function, double t)
{
    char message[256];
    if (fmu_phase_check(c, function, FMU_IN(FMU_EVENT) | FMU_IN(FMU_CONTINUOUS)) != FMU_OK) {
        return FMU_ERROR;
    }
    if (!isfinite(t)) {
        snprintf(message, sizeof message, "%s: the time is not finite", function);
        fmu_error(c, message);
        return FMU_ERROR;
    }
    c->time = t;
    return FMU_OK;
}

static int fmu_set_states(fmu_instance *c, const char *function, const double *x, size_t n)
{
    char message[256];
    size_t i;
    if (fmu_phase_check(c, function, FMU_IN(FMU_CONTINUOUS)) != FMU_OK
        || fmu_check_size(c, function, x, n, FMU_NSTATES, "states") != FMU_OK) {
        return FMU_ERROR;
    }
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            snprintf(message, sizeof message,
                     "%s at t = %.17g s: state %zu is NaN or infinite; nothing was set", function,
                     c->time, i);
            fmu_error(c, message);
            return FMU_ERROR;
        }
    }
    for (i = 0; i < n; ++i) {
        c->v[FMU_VR_Q + i] = x[i];
    }
    c->stale = 1;
    return FMU_OK;
}

static int fmu_get_states(fmu_instance *c, const char *function, double *x, size_t n)
{
    size_t i;
    if (fmu_phase_check(c, function, FMU_ANY) != FMU_OK
        || fmu_check_size(c, function, x, n, FMU_NSTATES, "states") != FMU_OK) {
        return FMU_ERROR;
    }
    for (i = 0; i < n; ++i) {
        x[i] = c->v[FMU_VR_Q + i];
    }
    return FMU_OK;
}

/* d/dt (q, qd) = (qd, qdd). */
static int fmu_get_derivatives(fmu_instance *c, const char *function, double *xdot, size_t n)
{
    size_t i;
    if (fmu_phase_check(c, function, FMU_IN(FMU_EVENT) | FMU_IN(FMU_CONTINUOUS)) != FMU_OK
        || fmu_check_size(c, function, xdot, n, FMU_NSTATES, "derivatives") != FMU_OK
        || fmu_compute(c, function) != FMU_OK) {
        return FMU_ERROR;
    }
    for (i = 0; i < n; ++i) {
        xdot[i] = c->v[FMU_VR_QD + i];
    }
    return FMU_OK;
}

/* Nominal values of the states (fmu_nominal: 1 rad for a joint, for a mode the amplitude that
   moves its beam's tip 1 mm or twists it 1 mrad), which an integrator scales its absolute
   tolerance by. */
static int fmu_get_nominals(fmu_instance *c, const char *function, double *x, size_t n)
{
    size_t i;
    if (fmu_phase_check(c, function, FMU_ANY) != FMU_OK
        || fmu_check_size(c, function, x, n, FMU_NSTATES, "nominals") != FMU_OK) {
        return FMU_ERROR;
    }
    for (i = 0; i < n; ++i) {
        x[i] = fmu_nominal[i];
    }
    return FMU_OK;
}
#endif
