"""Hostile input: every emitted function and the controller step, compiled with
-fsanitize=address,undefined,float-cast-overflow (aborting on the first report), fed NaN, Inf,
huge values and singular poses. Nothing may crash or write out of bounds; forward dynamics and the
controller must return an error code wherever they cannot give a finite answer, and never hand
back a non-finite torque or acceleration."""
from __future__ import annotations

import subprocess

import pytest

from helpers import generate
from helpers import SPEC_IDS, model_of

SANITIZE = ["-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-pedantic",
            "-fsanitize=address,undefined,float-cast-overflow", "-fno-sanitize-recover=all",
            "-fno-omit-frame-pointer"]
HOSTILE = ["NAN", "INFINITY", "-INFINITY", "1e300", "-1e300", "1e10", "-1e10", "0.0", "1e-300"]


def _hostile_params(ks):
    """C statements: `pp`, the runtime parameters, every value hostile in mode 0 (the spec's in
    mode 1)."""
    p = ks.name
    lines = [f"{p}_params pp = {p}_params_default;"]
    for r in ks.arm.runtime:
        if r.components:
            lines.append(f"if (mode == 0) fill(pp.{r.field}, {r.size}, hostile, 0);")
        else:
            lines.append(f"if (mode == 0) pp.{r.field} = hostile;")
    return " ".join(lines)


def driver(ks):
    p, P = ks.name, ks.name.upper()
    calls = []
    for k in ks.kernels:
        if not k.public:
            continue
        arrays = [a for a in k.inputs + k.outputs if not a.params]
        decls = [f"double {a.name}[{max(a.size, 1)}];" for a in arrays]
        fills = [f"fill({a.name}, {a.size}, hostile, mode);" for a in k.inputs if not a.params]
        args = ", ".join("&pp" if a.params else a.name for a in k.inputs + k.outputs)
        calls.append("{ " + _hostile_params(ks) + " " + " ".join(decls + fills)
                     + f" {p}_{k.name}({args}); }}")
    nt = len(ks.arm.task.rows)
    return f"""
#include <math.h>
#include <stdio.h>
#include "{p}_control.h"
#include "{p}_verify.h"

/* mode 0: every element x; mode 1: only the first, the others a regular value */
static void fill(double *a, int n, double x, int mode)
{{
    int i;
    for (i = 0; i < n; ++i) {{
        a[i] = (mode == 0 || i == 0) ? x : 0.3 + 0.1 * i;
    }}
}}

static int finite_all(const double *a, int n)
{{
    int i;
    for (i = 0; i < n; ++i) {{
        if (!isfinite(a[i])) {{
            return 0;
        }}
    }}
    return 1;
}}

int main(void)
{{
    const double values[] = {{ {", ".join(HOSTILE)} }};
    int v, mode, failures = 0;
    for (v = 0; v < (int)(sizeof values / sizeof values[0]); ++v) {{
        for (mode = 0; mode < 2; ++mode) {{
            double hostile = values[v];
            {chr(10).join(calls)}
            {{
                double q[{P}_NQ], qd[{P}_NQ], tau[{P}_NJ], qdd[{P}_NQ];
                int status;
                {_hostile_params(ks)}
                fill(q, {P}_NQ, hostile, mode);
                fill(qd, {P}_NQ, hostile, mode);
                fill(tau, {P}_NJ, hostile, mode);
                status = {p}_forward_dynamics(&pp, q, qd, tau, qdd);
                if (!finite_all(qdd, {P}_NQ) || (!isfinite(hostile) && status != {P}_ERR_NONFINITE_INPUT)) {{
                    printf("forward_dynamics: x=%g mode=%d status=%d\\n", hostile, mode, status);
                    ++failures;
                }}
            }}
            {{
                {p}_control_params par;
                {p}_control_state st;
                static {p}_control_work work;
                {p}_measurement me;
                {p}_desired de;
                double theta0[{P}_NJ], tau[{P}_NJ];
                int status, i, m;
                for (m = 0; m < 3; ++m) {{
                    {p}_control_default_params(&par);
                    par.mode = m;
                    for (i = 0; i < {P}_NP; ++i) {{
                        par.adapt[i] = (m == {P}_MODE_ADAPTIVE);
                        par.Gamma[i] = 1.0;
                    }}
                    fill(theta0, {P}_NJ, 0.4, 1);
                    if ({p}_control_init(&par, &st, theta0) != 0) {{
                        printf("init failed\\n");
                        ++failures;
                        continue;
                    }}
                    fill(me.theta, {P}_NJ, hostile, mode);
                    fill(me.thetadot, {P}_NJ, hostile, mode);
                    fill(me.rho, 3, hostile, mode);
                    fill(me.rhodot, 3, hostile, mode);
                    fill(me.q_e, {P}_NE1, hostile, mode);
                    fill(me.q_edot, {P}_NE1, hostile, mode);
                    fill(de.rho, 3, 0.2, 1);
                    fill(de.rhodot, 3, 0.0, 0);
                    fill(de.rhoddot, 3, 0.0, 0);
                    status = {p}_control_step(&par, &st, &work, 0.0, &me, &de, tau);
                    if (!finite_all(tau, {P}_NJ) || (!isfinite(hostile) && status == 0)
                        || (status != 0 && st.steps != 0) || !finite_all(st.alpha_hat, {P}_NP)) {{
                        printf("control_step: x=%g mode=%d ctrl=%d status=%d\\n", hostile, mode, m, status);
                        ++failures;
                    }}
                    {{
                        {p}_trajectory tr = {{0}};
                        {p}_desired d2;
                        tr.kind = {P}_TRAJ_JOINT_QUINTIC;
                        fill(tr.start, {P}_NJ3, 0.1, 1);
                        fill(tr.end, {P}_NJ3, 0.5, 1);
                        tr.move_time = 3.0;
                        tr.rest_time = 3.0;
                        tr.moves = 4;
                        status = {p}_trajectory_point(&tr, hostile, &d2);
                        if (status == 0 && (!finite_all(d2.rho, 3) || !finite_all(d2.rhoddot, 3))) {{
                            printf("trajectory: x=%g status=%d\\n", hostile, status);
                            ++failures;
                        }}
                    }}
                }}
            }}
        }}
    }}
    (void){nt};
    printf("failures %d\\n", failures);
    return failures != 0;
}}
"""


@pytest.mark.parametrize("name", SPEC_IDS)
def test_hostile_input_under_sanitizers(name, tmp_path):
    m = model_of(name)
    made = generate(m, tmp_path / name)
    out, ks = made.outdir, made.kernels
    (out / "hostile.c").write_text(driver(ks))
    exe = out / "hostile"
    subprocess.run(["cc", *SANITIZE, "-I", str(out), str(out / "hostile.c"),
                    str(out / f"{name}_model.c"), str(out / f"{name}_control.c"),
                    str(out / f"{name}_verify.c"), "-o", str(exe),
                    "-lm"], check=True, capture_output=True, text=True)
    result = subprocess.run([str(exe)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "failures 0" in result.stdout


def test_singular_poses_are_status_codes_for_the_paper_arm(tmp_path):
    """The straight arm and the folded arm: the controller reports a singular J_theta."""
    m = model_of("canterbury_arm")
    out = generate(m, tmp_path / "arm").outdir
    program = out / "singular.c"
    program.write_text("""
#include <stdio.h>
#include "canterbury_arm_control.h"
int main(void)
{
    const double poses[2][3] = {{0.3, 0.0, 0.2}, {0.3, 3.141592653589793, 0.2}};
    int k, failures = 0;
    for (k = 0; k < 2; ++k) {
        canterbury_arm_control_params par;
        canterbury_arm_control_state st;
        static canterbury_arm_control_work work;
        canterbury_arm_measurement me;
        canterbury_arm_desired de;
        double x[2 * CANTERBURY_ARM_NQ] = {0}, tau[3];
        int i, status;
        canterbury_arm_control_default_params(&par);
        for (i = 0; i < 3; ++i) {
            x[i] = poses[k][i];
        }
        canterbury_arm_control_init(&par, &st, poses[k]);
        canterbury_arm_measure_ideal(x, &me);
        for (i = 0; i < 3; ++i) {
            de.rho[i] = me.rho[i];
            de.rhodot[i] = 0;
            de.rhoddot[i] = 0;
        }
        status = canterbury_arm_control_step(&par, &st, &work, 0.0, &me, &de, tau);
        if (status != CANTERBURY_ARM_CONTROL_ERR_SINGULAR_JACOBIAN || tau[0] != 0 || tau[1] != 0 || tau[2] != 0) {
            printf("pose %d: status %d\\n", k, status);
            ++failures;
        }
    }
    return failures;
}
""")
    exe = out / "singular"
    subprocess.run(["cc", *SANITIZE, "-I", str(out), str(program), str(out / "canterbury_arm_model.c"),
                    str(out / "canterbury_arm_control.c"), "-o", str(exe), "-lm"], check=True,
                   capture_output=True, text=True)
    result = subprocess.run([str(exe)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
