/* Bad use of an FMI 2.0 FMU of flexarm, compiled with its sources under ASan and UBSan by
   tests/test_fmu.py: every wrong call must return an error status and log a message, never
   crash, and leave the instance usable; the step path must allocate nothing. One line per check:
   "<check> <status> <the last message logged>". The FMU's numbers come as macros: TOKEN (the
   instantiation token), KIND_CS, VR_TUNABLE (a tunable parameter), VR_OUTPUT, and for Model
   Exchange VR_INPUT, VR_STATE, NSTATES, for Co-Simulation VR_FIXED (a fixed parameter), VR_GAIN
   (a tunable gain), DT (the control period), STOP (the stop time, a whole number of periods). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_bad_use.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list ap;
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    va_start(ap, message);
    vsnprintf(last, sizeof last, message, ap);
    va_end(ap);
}

static void *allocate(size_t n, size_t size)
{
    allocations += watching;
    return calloc(n, size);
}

int main(void)
{
    fmi2CallbackFunctions callbacks = { logger, allocate, free, NULL, NULL };
    fmi2Component c;
    fmi2ValueReference vr;
    fmi2Real value, nan = NAN;
    int i;

    c = fmi2Instantiate("bad", KIND_CS ? fmi2CoSimulation : fmi2ModelExchange, "{not-the-guid}", "",
                        &callbacks, fmi2False, fmi2False);
    report("wrong_guid", c == NULL ? fmi2Error : fmi2OK);
    c = fmi2Instantiate("bad", KIND_CS ? fmi2ModelExchange : fmi2CoSimulation, TOKEN, "",
                        &callbacks, fmi2False, fmi2False);
    report("wrong_kind", c == NULL ? fmi2Error : fmi2OK);
    c = fmi2Instantiate("arm", KIND_CS ? fmi2CoSimulation : fmi2ModelExchange, TOKEN, "",
                        &callbacks, fmi2False, fmi2False);
    report("instantiate", c == NULL ? fmi2Error : fmi2OK);
    if (!c) {
        return 1;
    }
    report("setup", fmi2SetupExperiment(c, fmi2False, 0, 0, fmi2True, STOP));
    report("enter_init", fmi2EnterInitializationMode(c));
    vr = VR_TUNABLE;
    report("nan_parameter", fmi2SetReal(c, &vr, 1, &nan));
    vr = 100000;
    value = 1;
    report("unknown_reference", fmi2SetReal(c, &vr, 1, &value));
    vr = VR_OUTPUT;
    report("set_output", fmi2SetReal(c, &vr, 1, &value));
    report("exit_init", fmi2ExitInitializationMode(c));
#if KIND_CS
    vr = VR_FIXED;
    value = 1;
    report("fixed_after_init", fmi2SetReal(c, &vr, 1, &value));
    vr = VR_GAIN;
    report("nan_gain", fmi2SetReal(c, &vr, 1, &nan));
    report("half_period", fmi2DoStep(c, 0, DT / 2, fmi2True));
    report("wrong_time", fmi2DoStep(c, 1, DT, fmi2True));
    report("me_call_on_cs", fmi2SetTime(c, 0));
    watching = 1;
    for (i = 0; (i + 1) * DT <= STOP + 1e-12; ++i) {
        int status = fmi2DoStep(c, i * DT, DT, fmi2True);
        if (status != fmi2OK) {
            report("step", status);
            break;
        }
    }
    watching = 0;
    printf("allocations %d\n", allocations);
    report("steps_done", i * DT >= STOP - 1e-9 ? fmi2OK : fmi2Error);
    report("past_stop", fmi2DoStep(c, i * DT, DT, fmi2True));
#else
    {
        fmi2Real x[NSTATES], x0[NSTATES], dx[NSTATES], bad[NSTATES];
        report("continuous", fmi2EnterContinuousTimeMode(c));
        vr = VR_TUNABLE;
        value = 1;
        report("tunable_in_continuous", fmi2SetReal(c, &vr, 1, &value));
        vr = VR_STATE;
        report("state_after_init", fmi2SetReal(c, &vr, 1, &value));
        vr = VR_INPUT;
        report("nan_input", fmi2SetReal(c, &vr, 1, &nan));
        fmi2GetContinuousStates(c, x0, NSTATES);
        for (i = 0; i < NSTATES; ++i) {
            bad[i] = i == 1 ? NAN : x0[i];
        }
        report("nan_state", fmi2SetContinuousStates(c, bad, NSTATES));
        fmi2GetContinuousStates(c, x, NSTATES);
        report("state_kept", memcmp(x, x0, sizeof x) == 0 ? fmi2OK : fmi2Error);
        report("wrong_size", fmi2GetDerivatives(c, dx, NSTATES - 1));
        report("cs_call_on_me", fmi2DoStep(c, 0, 0.001, fmi2True));
        value = 0.5;
        fmi2SetReal(c, &vr, 1, &value);
        watching = 1; /* explicit Euler, 1000 steps of 0.1 ms: an integrator's calls */
        for (i = 0; i < 1000; ++i) {
            fmi2Boolean event, terminate;
            int status = fmi2SetTime(c, i * 1e-4);
            status |= fmi2SetContinuousStates(c, x, NSTATES);
            status |= fmi2GetDerivatives(c, dx, NSTATES);
            status |= fmi2CompletedIntegratorStep(c, fmi2True, &event, &terminate);
            if (status != fmi2OK) {
                report("integrate", status);
                break;
            }
            for (int k = 0; k < NSTATES; ++k) {
                x[k] += 1e-4 * dx[k];
            }
        }
        watching = 0;
        printf("allocations %d\n", allocations);
        report("integrated", i == 1000 ? fmi2OK : fmi2Error);
        report("event_mode", fmi2EnterEventMode(c));
        vr = VR_TUNABLE;
        value = -1e6; /* a payload no body has: the mass matrix is not positive definite */
        report("tunable_in_event", fmi2SetReal(c, &vr, 1, &value));
        report("not_positive_definite", fmi2GetDerivatives(c, dx, NSTATES));
    }
#endif
    report("terminate", fmi2Terminate(c));
    vr = VR_TUNABLE;
    value = 1;
    report("after_terminate", fmi2SetReal(c, &vr, 1, &value));
    fmi2FreeInstance(c);
    return 0;
}
