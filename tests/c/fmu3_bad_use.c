/* Bad use of an FMI 3.0 FMU of flexarm: fmu2_bad_use.c's checks through FMI 3.0's functions
   (the same macros, and the same output: "<check> <status> <the last message logged>"). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_bad_use.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    (void)env;
    (void)status;
    (void)category;
    snprintf(last, sizeof last, "%s", message);
}

static fmi3Instance instantiate(const char *token, int cs)
{
    if (cs) {
        return fmi3InstantiateCoSimulation("arm", token, "", fmi3False, fmi3False, fmi3False,
                                           fmi3False, NULL, 0, NULL, logger, NULL);
    }
    return fmi3InstantiateModelExchange("arm", token, "", fmi3False, fmi3False, NULL, logger);
}

int main(void)
{
    fmi3Instance c;
    fmi3ValueReference vr;
    fmi3Float64 value, nan = NAN;
    int i;

    c = instantiate("{not-the-token}", KIND_CS);
    report("wrong_guid", c == NULL ? fmi3Error : fmi3OK);
    c = instantiate(TOKEN, !KIND_CS);
    report("wrong_kind", c == NULL ? fmi3Error : fmi3OK);
    c = instantiate(TOKEN, KIND_CS);
    report("instantiate", c == NULL ? fmi3Error : fmi3OK);
    if (!c) {
        return 1;
    }
    report("setup", fmi3OK);
    report("enter_init", fmi3EnterInitializationMode(c, fmi3False, 0, 0, fmi3True, STOP));
    vr = VR_TUNABLE;
    report("nan_parameter", fmi3SetFloat64(c, &vr, 1, &nan, 1));
    vr = 100000;
    value = 1;
    report("unknown_reference", fmi3SetFloat64(c, &vr, 1, &value, 1));
    vr = VR_OUTPUT;
    report("set_output", fmi3SetFloat64(c, &vr, 1, &value, 1));
    report("exit_init", fmi3ExitInitializationMode(c));
#if KIND_CS
    {
        fmi3Boolean event, terminate, early;
        fmi3Float64 reached;
        vr = VR_FIXED;
        value = 1;
        report("fixed_after_init", fmi3SetFloat64(c, &vr, 1, &value, 1));
        vr = VR_GAIN;
        report("nan_gain", fmi3SetFloat64(c, &vr, 1, &nan, 1));
        report("half_period",
               fmi3DoStep(c, 0, DT / 2, fmi3True, &event, &terminate, &early, &reached));
        report("wrong_time", fmi3DoStep(c, 1, DT, fmi3True, &event, &terminate, &early, &reached));
        report("me_call_on_cs", fmi3SetTime(c, 0));
        watching = 1;
        for (i = 0; (i + 1) * DT <= STOP + 1e-12; ++i) {
            int status = fmi3DoStep(c, i * DT, DT, fmi3True, &event, &terminate, &early, &reached);
            if (status != fmi3OK) {
                report("step", status);
                break;
            }
        }
        watching = 0;
        printf("allocations %d\n", allocations);
        report("steps_done", i * DT >= STOP - 1e-9 ? fmi3OK : fmi3Error);
        report("past_stop",
               fmi3DoStep(c, i * DT, DT, fmi3True, &event, &terminate, &early, &reached));
    }
#else
    {
        fmi3Float64 x[NSTATES], x0[NSTATES], dx[NSTATES], bad[NSTATES];
        fmi3Boolean need, terminate, nominals, values, defined;
        fmi3Float64 next;
        report("event_update",
               fmi3UpdateDiscreteStates(c, &need, &terminate, &nominals, &values, &defined, &next));
        report("continuous", fmi3EnterContinuousTimeMode(c));
        vr = VR_TUNABLE;
        value = 1;
        report("tunable_in_continuous", fmi3SetFloat64(c, &vr, 1, &value, 1));
        vr = VR_STATE;
        report("state_after_init", fmi3SetFloat64(c, &vr, 1, &value, 1));
        vr = VR_INPUT;
        report("nan_input", fmi3SetFloat64(c, &vr, 1, &nan, 1));
        fmi3GetContinuousStates(c, x0, NSTATES);
        for (i = 0; i < NSTATES; ++i) {
            bad[i] = i == 1 ? NAN : x0[i];
        }
        report("nan_state", fmi3SetContinuousStates(c, bad, NSTATES));
        fmi3GetContinuousStates(c, x, NSTATES);
        report("state_kept", memcmp(x, x0, sizeof x) == 0 ? fmi3OK : fmi3Error);
        report("wrong_size", fmi3GetContinuousStateDerivatives(c, dx, NSTATES - 1));
        report("cs_call_on_me", fmi3DoStep(c, 0, 0.001, fmi3True, NULL, NULL, NULL, NULL));
        value = 0.5;
        fmi3SetFloat64(c, &vr, 1, &value, 1);
        watching = 1;
        for (i = 0; i < 1000; ++i) {
            fmi3Boolean event, stop;
            int status = fmi3SetTime(c, i * 1e-4);
            status |= fmi3SetContinuousStates(c, x, NSTATES);
            status |= fmi3GetContinuousStateDerivatives(c, dx, NSTATES);
            status |= fmi3CompletedIntegratorStep(c, fmi3True, &event, &stop);
            if (status != fmi3OK) {
                report("integrate", status);
                break;
            }
            for (int k = 0; k < NSTATES; ++k) {
                x[k] += 1e-4 * dx[k];
            }
        }
        watching = 0;
        printf("allocations %d\n", allocations);
        report("integrated", i == 1000 ? fmi3OK : fmi3Error);
        report("event_mode", fmi3EnterEventMode(c));
        vr = VR_TUNABLE;
        value = -1e6;
        report("tunable_in_event", fmi3SetFloat64(c, &vr, 1, &value, 1));
        report("not_positive_definite", fmi3GetContinuousStateDerivatives(c, dx, NSTATES));
    }
#endif
    report("terminate", fmi3Terminate(c));
    vr = VR_TUNABLE;
    value = 1;
    report("after_terminate", fmi3SetFloat64(c, &vr, 1, &value, 1));
    fmi3FreeInstance(c);
    return 0;
}
