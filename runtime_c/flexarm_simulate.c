/* flexarm C runtime: the closed-loop simulation driver of `flexarm simulate` (not part of an
   emitted folder). The plant is integrated by RK4 with the torque held between samples, sensed
   ideally or as the paper's rig did (section 7.1: quantised encoders, rates by differencing
   through a Butterworth filter, the tip from strain gauges), and controlled by the arm's
   NAME_control_step at its rate. One log row per sample.

   Bound like flexarm_control.c: the including simulate.c defines FLEXARM_ARM(name) and
   FLEXARM_ARM_MACRO(name) for the controller's arm, FLEXARM_PLANT(name) for the plant's model
   (the same arm, or a variant with the same coordinates), the log layout SIM_COL_* and
   SIM_LOG_WIDTH, and the tables
     static const int sim_beam_offset[NB], sim_beam_modes[NB]  each beam's first coordinate in q
                                                               and its number of modes
     static const flexarm_real sim_psi2[]                      per beam, psi_k''(x_i): gauges x modes
     static const flexarm_real sim_modes_from_curvature[]      per beam, its pseudo-inverse
     static void (*const sim_gauges[NB])(const flexarm_real *, flexarm_real *)
                                                               the arm's NAME_gauges_<beam>
   and for a spatial arm (whose sim_psi2 rows are each beam's readings: v'', w'', phi')
     static const int sim_beam_readings[NB]                    each beam's readings per sample
     SIM_READINGS                                              all of them */
#ifdef FLEXARM_ARM

#include "flexarm_filter.h"
#include "flexarm_linalg.h"
#include "flexarm_rk4.h"
#include "flexarm_so3.h"

#define FX(name) FLEXARM_ARM(name)
#define SIM_NQ FLEXARM_ARM_MACRO(NQ)
#define SIM_NJ FLEXARM_ARM_MACRO(NJ)
#define SIM_NE FLEXARM_ARM_MACRO(NE)
#define SIM_NE1 FLEXARM_ARM_MACRO(NE1)
#define SIM_NP FLEXARM_ARM_MACRO(NP)
#define SIM_NB FLEXARM_ARM_MACRO(NB)
#define SIM_GAUGES FLEXARM_ARM_MACRO(GAUGES)
#define SIM_NV FLEXARM_ARM_MACRO(NV)
#define SIM_NPOSE FLEXARM_ARM_MACRO(NPOSE)
#define SIM_SPATIAL FLEXARM_ARM_MACRO(SPATIAL)
#if SIM_SPATIAL
#define SIM_TIP_POSE FLEXARM_PLANT(tip_transform)
#define SIM_TIPS 5 /* per beam (v, v', w, w', phi) at its tip */
#define SIM_BEAM_READINGS_MAX (3 * SIM_GAUGES)
#define SIM_BEAM_READINGS(b) sim_beam_readings[b]
#else
#define SIM_TIP_POSE FLEXARM_PLANT(tip_pose)
#define SIM_TIPS 2 /* per beam (u, u') at its tip */
#define SIM_BEAM_READINGS_MAX SIM_GAUGES
#define SIM_BEAM_READINGS(b) SIM_GAUGES
#endif
#ifndef SIM_READINGS
#define SIM_READINGS (SIM_NB * SIM_GAUGES) /* gauge readings per sample: the curvatures */
#endif

typedef struct {
    int realistic;
    flexarm_real encoder_step; /* rad per encoder count */
    flexarm_real cutoff_hz;
} FX(sim_sensing);

typedef struct {
    flexarm_butter2 filter;
    flexarm_rate_filter joints[SIM_NJ];
    flexarm_rate_filter tip[SIM_NV];
    flexarm_rate_filter modes[SIM_NE1];
#if SIM_SPATIAL
    flexarm_real previous_rotation[9]; /* the measured tip's, for its angular velocity */
    int rotation_primed;
#endif
} sim_sensor_state;

static int plant_dynamics(void *context, flexarm_real t, const flexarm_real *x,
                          const flexarm_real *u, flexarm_real *xdot)
{
    /* context: the plant's runtime parameters */
    const FLEXARM_PLANT(params) *plant = (const FLEXARM_PLANT(params) *)context;
    int i;
    (void)t;
    if (FLEXARM_PLANT(forward_dynamics)(plant, x, x + SIM_NQ, u, xdot + SIM_NQ) != 0) {
        return FLEXARM_CONTROL_ERR_PLANT;
    }
    for (i = 0; i < SIM_NQ; ++i) {
        xdot[i] = x[SIM_NQ + i];
    }
    return 0;
}

/* the true tip and its rate, from the plant */
static void true_tip(const flexarm_real x[2 * SIM_NQ], flexarm_real rho[SIM_NPOSE],
                     flexarm_real rhodot[SIM_NV])
{
    flexarm_real Jt[SIM_NV * SIM_NJ], Je[SIM_NV * SIM_NE1], shift[SIM_NV];
    int i;
    /* kinematics: no runtime parameter enters them */
    SIM_TIP_POSE(&FLEXARM_PLANT(params_default), x, rho);
    FLEXARM_PLANT(jacobians)(&FLEXARM_PLANT(params_default), x, Jt, Je);
    flexarm_matvec(SIM_NV, SIM_NJ, Jt, x + SIM_NQ, rhodot);
    flexarm_matvec(SIM_NV, SIM_NE, Je, x + SIM_NQ + SIM_NJ, shift);
    for (i = 0; i < SIM_NV; ++i) {
        rhodot[i] += shift[i];
    }
}

/* a pose as the log's task coordinates: (x, y, phi), or a spatial arm's (p, log R) */
static void log_pose(const flexarm_real pose[SIM_NPOSE], flexarm_real *out)
{
#if SIM_SPATIAL
    flexarm_transform_coordinates(pose, out);
#else
    int i;
    for (i = 0; i < 3; ++i) {
        out[i] = pose[i];
    }
#endif
}

#if SIM_SPATIAL
/* The measured tip's twist: the position's rate by filtered differencing, the angular velocity
   (base frame) as log(R_k R_{k-1}^T) / dt through the same filter per component (zero on the
   first sample), since a rotation has no coordinates to difference. */
static void sim_twist_step(sim_sensor_state *ss, const flexarm_real T[16], flexarm_real dt,
                           flexarm_real twist[6])
{
    flexarm_real R[9], p[3], E[9], w[3] = { 0, 0, 0 };
    int i;
    flexarm_transform_split(T, R, p);
    if (ss->rotation_primed) {
        flexarm_so3_mul_transposed(R, ss->previous_rotation, E);
        flexarm_so3_log(E, w);
    }
    for (i = 0; i < 9; ++i) {
        ss->previous_rotation[i] = R[i];
    }
    ss->rotation_primed = 1;
    for (i = 0; i < 3; ++i) {
        twist[i] = flexarm_rate_step(&ss->filter, &ss->tip[i], p[i], dt);
        twist[3 + i] = flexarm_butter2_step(&ss->filter, &ss->tip[3 + i], w[i] / dt);
    }
}
#endif

static void sense(const FX(sim_sensing) *cfg, sim_sensor_state *ss,
                  const flexarm_real x[2 * SIM_NQ], const flexarm_real *noise, flexarm_real dt,
                  FX(measurement) *m)
{
    flexarm_real rho_true[SIM_NPOSE], rhodot_true[SIM_NV], theta[SIM_NJ],
        tips[SIM_TIPS * SIM_NB + 1], kappa[SIM_BEAM_READINGS_MAX];
    flexarm_real qe[SIM_NE1];
    int i, j, b;
    const flexarm_real *psi2 = 0, *from_curvature = 0;
    true_tip(x, rho_true, rhodot_true);
    if (!cfg->realistic) {
        for (i = 0; i < SIM_NJ; ++i) {
            m->theta[i] = x[i];
            m->thetadot[i] = x[SIM_NQ + i];
        }
        for (i = 0; i < SIM_NPOSE; ++i) {
            m->rho[i] = rho_true[i];
        }
        for (i = 0; i < SIM_NV; ++i) {
            m->rhodot[i] = rhodot_true[i];
        }
        for (i = 0; i < SIM_NE1; ++i) {
            m->q_e[i] = (i < SIM_NE) ? x[SIM_NJ + i] : 0;
            m->q_edot[i] = (i < SIM_NE) ? x[SIM_NQ + SIM_NJ + i] : 0;
        }
        return;
    }
    /* quantised encoders, rates by filtered differencing */
    for (i = 0; i < SIM_NJ; ++i) {
        theta[i] = cfg->encoder_step * FLEXARM_FLOOR(x[i] / cfg->encoder_step + (flexarm_real)0.5);
        m->theta[i] = theta[i];
        m->thetadot[i] = flexarm_rate_step(&ss->filter, &ss->joints[i], theta[i], dt);
    }
    for (i = 0; i < SIM_NE1; ++i) {
        qe[i] = 0;
    }
    /* strain gauges: readings at the gauges (+ noise), the fits, forward kinematics (a spatial
       beam's readings: GAUGES per family it has, v'', w'', phi') */
    (void)kappa;
    (void)j;
    (void)psi2;
    (void)from_curvature;
#if SIM_NB > 0
    psi2 = sim_psi2;
    from_curvature = sim_modes_from_curvature;
    for (b = 0; b < SIM_NB; ++b) {
        int modes = sim_beam_modes[b], offset = sim_beam_offset[b], readings = SIM_BEAM_READINGS(b);
        for (i = 0; i < readings; ++i) {
            flexarm_real sum = noise ? noise[i] : 0;
            for (j = 0; j < modes; ++j) {
                sum += psi2[i * modes + j] * x[offset + j];
            }
            kappa[i] = sum;
        }
        sim_gauges[b](kappa, tips + SIM_TIPS * b);
        for (j = 0; j < modes; ++j) {
            flexarm_real sum = 0;
            for (i = 0; i < readings; ++i) {
                sum += from_curvature[j * readings + i] * kappa[i];
            }
            qe[offset - SIM_NJ + j] = sum;
        }
        psi2 += readings * modes;
        from_curvature += modes * readings;
        noise = noise ? noise + readings : 0;
    }
#else
    (void)b;
    (void)noise;
#endif
    tips[SIM_TIPS * SIM_NB] = 0;
#if SIM_SPATIAL
    FX(tip_transform_from_beam_tips)(&FX(params_default), theta, tips, m->rho);
    sim_twist_step(ss, m->rho, dt, m->rhodot);
#else
    FX(tip_pose_from_beam_tips)(&FX(params_default), theta, tips, m->rho);
    for (i = 0; i < 3; ++i) {
        m->rhodot[i] = flexarm_rate_step(&ss->filter, &ss->tip[i], m->rho[i], dt);
    }
#endif
    for (i = 0; i < SIM_NE1; ++i) {
        m->q_e[i] = qe[i];
        m->q_edot[i] = flexarm_rate_step(&ss->filter, &ss->modes[i], qe[i], dt);
    }
}

static void sim_reset_channel(flexarm_rate_filter *c)
{
    c->z1 = c->z2 = c->previous = 0;
    c->primed = 0;
}

/* A run in pieces: everything that carries from one control period to the next besides the
   plant state x (the controller's state, the sensor filters, the periods done), caller-owned so
   that a run can be advanced a chunk at a time (e.g. to answer an interrupt between chunks) with
   exactly the operations of one call of NAME_simulate; and the controller's workspace, which
   carries nothing but is the run's to own. */
typedef struct {
    FX(control_state) control;
    FX(control_work) work;
    sim_sensor_state sensors;
    long done; /* control periods completed */
} FX(sim_state);

/* sizeof(NAME_sim_state), for a caller that allocates it without the header */
long FX(sim_state_size)(void)
{
    return (long)sizeof(FX(sim_state));
}

/* Start a run from x (2 NQ): the controller initialised at x, the rate filters reset. Returns 0 or
   the controller's status. */
int FX(simulate_init)(const FX(control_params) *p, const FX(sim_sensing) *cfg,
                      const flexarm_real *x, FX(sim_state) *st)
{
    int i;
    st->done = 0;
    flexarm_butter2_design(cfg->cutoff_hz, 1 / p->dt, &st->sensors.filter);
    for (i = 0; i < SIM_NJ; ++i) {
        sim_reset_channel(&st->sensors.joints[i]);
    }
    for (i = 0; i < SIM_NV; ++i) {
        sim_reset_channel(&st->sensors.tip[i]);
    }
#if SIM_SPATIAL
    st->sensors.rotation_primed = 0;
#endif
    for (i = 0; i < SIM_NE1; ++i) {
        sim_reset_channel(&st->sensors.modes[i]);
    }
    return FX(control_init)(p, &st->control, x);
}

/* The first half of control period k of a run (st from NAME_simulate_init): the plant state x
   sensed (noise: this sample's SIM_READINGS gauge reading noise values, or NULL), the desired
   point, the controller's torque tau[NJ] and the period's log row (SIM_LOG_WIDTH). Returns 0 or
   the first error's status. */
static int sim_sample(const FX(control_params) *p, const FX(trajectory) *tr,
                      const FX(sim_sensing) *cfg, FX(sim_state) *st, long k, const flexarm_real *x,
                      const flexarm_real *noise, flexarm_real *row, flexarm_real tau[SIM_NJ])
{
    FX(measurement) m;
    FX(desired) d;
    flexarm_real rho[SIM_NPOSE], rhodot[SIM_NV], t = (flexarm_real)k * p->dt;
    int i, status;
    sense(cfg, &st->sensors, x, noise, p->dt, &m);
    if ((status = FX(trajectory_point)(tr, t, &d)) != 0) {
        return status;
    }
    if ((status = FX(control_step)(p, &st->control, &st->work, t, &m, &d, tau)) != 0) {
        return status;
    }
    true_tip(x, rho, rhodot);
    row[0] = t;
    for (i = 0; i < 2 * SIM_NQ; ++i) {
        row[1 + i] = x[i];
    }
    log_pose(rho, row + SIM_COL_RHO);
    log_pose(m.rho, row + SIM_COL_RHO_MEASURED);
    log_pose(d.rho, row + SIM_COL_RHO_D);
    for (i = 0; i < SIM_NV; ++i) {
        row[SIM_COL_RHODOT + i] = rhodot[i];
        row[SIM_COL_RHODOT_D + i] = d.rhodot[i];
    }
    for (i = 0; i < SIM_NJ; ++i) {
        row[SIM_COL_TAU + i] = tau[i];
        row[SIM_COL_TAU_FF + i] = st->control.tau_ff[i];
        row[SIM_COL_TAU_FB + i] = st->control.tau_fb[i];
    }
    for (i = 0; i < SIM_NP; ++i) {
        row[SIM_COL_ALPHA_HAT + i] = st->control.alpha_hat[i];
    }
    return 0;
}

/* The second half of control period k: the plant (runtime parameters `plant`) from x over the
   period in `substeps` steps of `integrator` (FLEXARM_RK4 or FLEXARM_DOP853) with tau held. */
static int sim_advance(const FX(control_params) *p, const FLEXARM_PLANT(params) * plant, long k,
                       int substeps, int integrator, flexarm_real *x,
                       const flexarm_real tau[SIM_NJ])
{
    flexarm_real work[FLEXARM_INTEGRATOR_WORK(2 * SIM_NQ)];
    return flexarm_zoh_advance_by(integrator, plant_dynamics, (void *)plant,
                                  (flexarm_real)k * p->dt, p->dt, substeps, 2 * SIM_NQ, x, tau,
                                  work);
}

/* Continue a run (st from NAME_simulate_init, x updated in place) up to control period `until`
   (absolute, from the run's start), the plant with the runtime parameters `plant` (which may
   change between chunks: a payload grasped or released). noise: SIM_READINGS gauge reading
   noise values (NB * GAUGES curvatures on a planar arm) per step of the whole run, or NULL.
   log: the whole run's rows of SIM_LOG_WIDTH; this call writes rows st->done to until - 1.
   Returns 0 or the first error's status; *done (and st->done) is the number of completed
   periods of the run. */
int FX(simulate_chunk)(const FX(control_params) *p, const FLEXARM_PLANT(params) * plant,
                       const FX(trajectory) *tr, const FX(sim_sensing) *cfg, FX(sim_state) *st,
                       long until, int substeps, int integrator, flexarm_real *x,
                       const flexarm_real *noise, flexarm_real *log, long *done)
{
    flexarm_real tau[SIM_NJ];
    long k;
    int status = 0;
    for (k = st->done; k < until; ++k) {
        if ((status = sim_sample(p, tr, cfg, st, k, x, noise ? noise + k * SIM_READINGS : 0,
                                 log + k * SIM_LOG_WIDTH, tau))
            != 0) {
            break;
        }
        if ((status = sim_advance(p, plant, k, substeps, integrator, x, tau)) != 0) {
            break;
        }
        st->done = k + 1;
    }
    *done = st->done;
    return status;
}

/* Run n_steps control periods from x (2 NQ, updated in place) in one call: NAME_simulate_init and
   one NAME_simulate_chunk. noise: SIM_READINGS gauge reading noise values per step, or NULL.
   log: n_steps rows of SIM_LOG_WIDTH. Returns 0 or the first error's status; *done is the number
   of completed periods. */
int FX(simulate)(const FX(control_params) *p, const FLEXARM_PLANT(params) * plant,
                 const FX(trajectory) *tr, const FX(sim_sensing) *cfg, int n_steps, int substeps,
                 int integrator, flexarm_real *x, const flexarm_real *noise, flexarm_real *log,
                 int *done)
{
    FX(sim_state) st;
    long completed = 0;
    int status;
    *done = 0;
    if ((status = FX(simulate_init)(p, cfg, x, &st)) != 0) {
        return status;
    }
    status = FX(simulate_chunk)(p, plant, tr, cfg, &st, n_steps, substeps, integrator, x, noise,
                                log, &completed);
    *done = (int)completed;
    return status;
}

#else
/* No arm is bound: ISO C wants at least one declaration in a translation unit. */
typedef int flexarm_simulate_unbound;
#endif /* FLEXARM_ARM */
