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
                                                               the arm's NAME_gauges_<beam> */
#ifdef FLEXARM_ARM

#include "flexarm_filter.h"
#include "flexarm_linalg.h"
#include "flexarm_rk4.h"

#define FX(name) FLEXARM_ARM(name)
#define SIM_NQ FLEXARM_ARM_MACRO(NQ)
#define SIM_NJ FLEXARM_ARM_MACRO(NJ)
#define SIM_NE FLEXARM_ARM_MACRO(NE)
#define SIM_NE1 FLEXARM_ARM_MACRO(NE1)
#define SIM_NP FLEXARM_ARM_MACRO(NP)
#define SIM_NB FLEXARM_ARM_MACRO(NB)
#define SIM_GAUGES FLEXARM_ARM_MACRO(GAUGES)

typedef struct {
    int realistic;
    flexarm_real encoder_step; /* rad per encoder count */
    flexarm_real cutoff_hz;
} FX(sim_sensing);

typedef struct {
    flexarm_butter2 filter;
    flexarm_rate_filter joints[SIM_NJ];
    flexarm_rate_filter tip[3];
    flexarm_rate_filter modes[SIM_NE1];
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
static void true_tip(const flexarm_real x[2 * SIM_NQ], flexarm_real rho[3], flexarm_real rhodot[3])
{
    flexarm_real Jt[3 * SIM_NJ], Je[3 * SIM_NE1], shift[3];
    int i;
    /* kinematics: no runtime parameter enters them */
    FLEXARM_PLANT(tip_pose)(&FLEXARM_PLANT(params_default), x, rho);
    FLEXARM_PLANT(jacobians)(&FLEXARM_PLANT(params_default), x, Jt, Je);
    flexarm_matvec(3, SIM_NJ, Jt, x + SIM_NQ, rhodot);
    flexarm_matvec(3, SIM_NE, Je, x + SIM_NQ + SIM_NJ, shift);
    for (i = 0; i < 3; ++i) {
        rhodot[i] += shift[i];
    }
}

static void sense(const FX(sim_sensing) *cfg, sim_sensor_state *ss,
                  const flexarm_real x[2 * SIM_NQ], const flexarm_real *noise, flexarm_real dt,
                  FX(measurement) *m)
{
    flexarm_real rho_true[3], rhodot_true[3], theta[SIM_NJ], tips[2 * SIM_NB + 1],
        kappa[SIM_GAUGES];
    flexarm_real qe[SIM_NE1];
    int i, j, b;
    const flexarm_real *psi2 = 0, *from_curvature = 0;
    true_tip(x, rho_true, rhodot_true);
    if (!cfg->realistic) {
        for (i = 0; i < SIM_NJ; ++i) {
            m->theta[i] = x[i];
            m->thetadot[i] = x[SIM_NQ + i];
        }
        for (i = 0; i < 3; ++i) {
            m->rho[i] = rho_true[i];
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
    /* strain gauges: curvature at the gauges (+ noise), the cubic fit, forward kinematics */
    (void)kappa;
    (void)j;
    (void)psi2;
    (void)from_curvature;
#if SIM_NB > 0
    psi2 = sim_psi2;
    from_curvature = sim_modes_from_curvature;
    for (b = 0; b < SIM_NB; ++b) {
        int modes = sim_beam_modes[b], offset = sim_beam_offset[b];
        for (i = 0; i < SIM_GAUGES; ++i) {
            flexarm_real sum = noise ? noise[b * SIM_GAUGES + i] : 0;
            for (j = 0; j < modes; ++j) {
                sum += psi2[i * modes + j] * x[offset + j];
            }
            kappa[i] = sum;
        }
        sim_gauges[b](kappa, tips + 2 * b);
        for (j = 0; j < modes; ++j) {
            flexarm_real sum = 0;
            for (i = 0; i < SIM_GAUGES; ++i) {
                sum += from_curvature[j * SIM_GAUGES + i] * kappa[i];
            }
            qe[offset - SIM_NJ + j] = sum;
        }
        psi2 += SIM_GAUGES * modes;
        from_curvature += modes * SIM_GAUGES;
    }
#else
    (void)b;
    (void)noise;
#endif
    tips[2 * SIM_NB] = 0;
    FX(tip_pose_from_beam_tips)(&FX(params_default), theta, tips, m->rho);
    for (i = 0; i < 3; ++i) {
        m->rhodot[i] = flexarm_rate_step(&ss->filter, &ss->tip[i], m->rho[i], dt);
    }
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
   exactly the operations of one call of NAME_simulate. */
typedef struct {
    FX(control_state) control;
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
    for (i = 0; i < 3; ++i) {
        sim_reset_channel(&st->sensors.tip[i]);
    }
    for (i = 0; i < SIM_NE1; ++i) {
        sim_reset_channel(&st->sensors.modes[i]);
    }
    return FX(control_init)(p, &st->control, x);
}

/* Continue a run (st from NAME_simulate_init, x updated in place) up to control period `until`
   (absolute, from the run's start), the plant with the runtime parameters `plant` (which may
   change between chunks: a payload grasped or released). noise: NB * GAUGES gauge curvature
   noise values per step of the whole run, or NULL. log: the whole run's rows of SIM_LOG_WIDTH; this call writes rows
   st->done to until - 1. Returns 0 or the first error's status; *done (and st->done) is the number
   of completed periods of the run. */
int FX(simulate_chunk)(const FX(control_params) *p, const FLEXARM_PLANT(params) * plant,
                       const FX(trajectory) *tr, const FX(sim_sensing) *cfg, FX(sim_state) *st,
                       long until, int substeps, flexarm_real *x, const flexarm_real *noise,
                       flexarm_real *log, long *done)
{
    FX(measurement) m;
    FX(desired) d;
    flexarm_real tau[SIM_NJ], work[10 * SIM_NQ], rho[3], rhodot[3];
    long k;
    int i, status = 0;
    for (k = st->done; k < until; ++k) {
        flexarm_real t = (flexarm_real)k * p->dt, *row = log + k * SIM_LOG_WIDTH;
        sense(cfg, &st->sensors, x, noise ? noise + k * SIM_NB * SIM_GAUGES : 0, p->dt, &m);
        if ((status = FX(trajectory_point)(tr, t, &d)) != 0) {
            break;
        }
        if ((status = FX(control_step)(p, &st->control, t, &m, &d, tau)) != 0) {
            break;
        }
        true_tip(x, rho, rhodot);
        row[0] = t;
        for (i = 0; i < 2 * SIM_NQ; ++i) {
            row[1 + i] = x[i];
        }
        for (i = 0; i < 3; ++i) {
            row[SIM_COL_RHO + i] = rho[i];
            row[SIM_COL_RHODOT + i] = rhodot[i];
            row[SIM_COL_RHO_MEASURED + i] = m.rho[i];
            row[SIM_COL_RHO_D + i] = d.rho[i];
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
        if ((status = flexarm_zoh_advance(plant_dynamics, (void *)plant, t, p->dt, substeps,
                                          2 * SIM_NQ, x, tau, work))
            != 0) {
            break;
        }
        st->done = k + 1;
    }
    *done = st->done;
    return status;
}

/* Run n_steps control periods from x (2 NQ, updated in place) in one call: NAME_simulate_init and
   one NAME_simulate_chunk. noise: NB * GAUGES gauge curvature noise values per step, or NULL.
   log: n_steps rows of SIM_LOG_WIDTH. Returns 0 or the first error's status; *done is the number
   of completed periods. */
int FX(simulate)(const FX(control_params) *p, const FLEXARM_PLANT(params) * plant,
                 const FX(trajectory) *tr, const FX(sim_sensing) *cfg, int n_steps, int substeps,
                 flexarm_real *x, const flexarm_real *noise, flexarm_real *log, int *done)
{
    FX(sim_state) st;
    long completed = 0;
    int status;
    *done = 0;
    if ((status = FX(simulate_init)(p, cfg, x, &st)) != 0) {
        return status;
    }
    status =
        FX(simulate_chunk)(p, plant, tr, cfg, &st, n_steps, substeps, x, noise, log, &completed);
    *done = (int)completed;
    return status;
}

#else
/* No arm is bound: ISO C wants at least one declaration in a translation unit. */
typedef int flexarm_simulate_unbound;
#endif /* FLEXARM_ARM */
