"""`flexarm import-urdf` (flexarm.spec.urdf): a URDF chain as a spec.

(a) mistakes are clean messages, exit 2, no traceback and no file; (b) the UR5 and the Panda
import to specs that load; (c) the imported chains equal Pinocchio's model of the same URDF
(fixed joints merged by Pinocchio itself, the Panda's fingers locked at 0 by buildReducedModel):
M, h, g, the tip pose and its Jacobian to 1e-12, from a small numpy Newton-Euler of the spec's
chain here and, where flexarm.derive models spatial arms, from the derived model too; (d) the
rigid-robot regressor of the UR5 against Pinocchio's; the bundled robot_specs/ur5_flexible.yaml is
what its command writes.
"""
from __future__ import annotations

import importlib.metadata
import shlex
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexarm.cli import main
from flexarm.spec import Joint, load_spec, load_spec_text
from flexarm.spec.geometry import axis_rotation, rigid_view, skew
from flexarm.spec.urdf import import_urdf, load_urdf, matrix_rpy, parse_flexible, _rpy_matrix

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = Path(str(importlib.metadata.distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots")))
UR5 = ROBOTS / "ur_description/urdf/ur5_robot.urdf"
PANDA = ROBOTS / "panda_description/urdf/panda.urdf"
TOLERANCE = 1e-12


def _run(capsys, *argv):
    code = main(["import-urdf", *map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


def _imported(tmp_path, urdf, *options):
    out = tmp_path / f"{Path(urdf).stem}.yaml"
    assert main(["import-urdf", str(urdf), *options, "-o", str(out)]) == 0
    return load_spec(out), out.read_text(encoding="utf-8")


# -- (a) mistakes ------------------------------------------------------------------------------


BAD = [
    (["missing.urdf", "--tip", "tool0"], "missing.urdf: no such file"),
    (["{notxml}", "--tip", "tool0"], "not a URDF file"),
    (["{ur5}", "--tip", "tool"], "--tip: no link 'tool' in ur5_robot.urdf: did you mean 'tool0'?"),
    (["{ur5}", "--tip", "tool0", "--base", "bse_link"], "did you mean 'base_link'?"),
    (["{ur5}", "--tip", "shoulder_link", "--base", "forearm_link"],
     "--tip shoulder_link is not downstream of --base forearm_link"),
    (["{ur5}", "--tip", "base_link"], "no revolute or continuous joint between world and base_link"),
    (["{ur5}", "--tip", "tool0", "--flexible", "upper_arm_link"], "expected LINK:key=value"),
    (["{ur5}", "--tip", "tool0", "--flexible", "upper_arm_link:EI"], "expected key=value"),
    (["{ur5}", "--tip", "tool0", "--flexible", "upper_arm_link:EI=1e4,mode=2"],
     "unknown key 'mode': did you mean 'modes'? valid keys: EI, modes"),
    (["{ur5}", "--tip", "tool0", "--flexible", "upper_arm_link:modes=2"], "EI is required"),
    (["{ur5}", "--tip", "tool0", "--flexible", "upper_arm_link:EI=abc"], "EI must be a number"),
    (["{ur5}", "--tip", "tool0", "--flexible", "upper_arm_link:EI=1e4,GJ=1e4"],
     "torsion needs both GJ and polar_inertia"),
    (["{ur5}", "--tip", "tool0", "--flexible", "upper_arm_lnk:EI=1e4"],
     "'upper_arm_lnk' is not a moving link of the chain from world to tool0: did you mean "
     "'upper_arm_link'? moving links: shoulder_link, upper_arm_link"),
    (["{ur5}", "--tip", "tool0", "--flexible", "upper_arm_link:EI=1e30"],
     "the imported spec does not validate"),
    (["{ur5}", "--tip", "tool0", "--gravity", "0,-9.81"], "--gravity: expected three"),
    (["{panda}", "--tip", "panda_leftfinger"],
     "joint 'panda_finger_joint1' on the path from panda_link0 to panda_leftfinger is prismatic"),
    (["{ur5}"], "the following arguments are required: --tip"),
]


@pytest.mark.parametrize("argv, message", BAD, ids=[m[:40] for _, m in BAD])
def test_mistakes_are_clean(tmp_path, capsys, argv, message):
    notxml = tmp_path / "robot.urdf"
    notxml.write_text("this is not xml at all\n")
    out = tmp_path / "out.yaml"
    argv = [a.format(ur5=UR5, panda=PANDA, notxml=notxml) for a in argv]
    code, stdout, stderr = _run(capsys, *argv, "-o", out)
    assert code == 2, stderr
    assert message in stderr, stderr
    assert "Traceback" not in stderr
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["robot.urdf"]    # no partial file either


def test_malformed_urdf(tmp_path, capsys):
    broken = tmp_path / "broken.urdf"
    broken.write_text('<robot name="r"><link name="a"/><joint name="j" type="revolute">'
                      '<parent link="a"/><child link="b"/></joint></robot>')
    code, _, stderr = _run(capsys, broken, "--tip", "b", "-o", tmp_path / "o.yaml")
    assert code == 2 and "its child link 'b' is not a <link> of the robot" in stderr


def test_flexible_syntax():
    option = parse_flexible("l:EI=3,modes=3,shape=clamped_free,foreshortening=true,GJ=1,"
                            "polar_inertia=0.01,torsion_modes=2,EIz=4,damping_ratio=0.02,mass=1")
    assert option.link == "l" and option.values["modes"] == 3
    assert option.values["foreshortening"] is True and option.values["shape"] == "clamped_free"


# -- (b) the UR5 and the Panda import and load ------------------------------------------------


def test_ur5_imports(tmp_path, capsys):
    spec, text = _imported(tmp_path, UR5, "--tip", "tool0")
    assert text.startswith("# Made by: flexarm import-urdf ")
    assert [j.name for j in spec.joints] == ["shoulder_pan_joint", "shoulder_lift_joint",
                                             "elbow_joint", "wrist_1_joint", "wrist_2_joint",
                                             "wrist_3_joint"]
    j = spec.joints[0]
    assert (j.lower_limit, j.upper_limit, j.torque_limit, j.velocity_limit) == \
        (-6.28318530718, 6.28318530718, 150.0, 3.15)
    assert spec.payload.mass == 0.0 and spec.end_effector.offset3 == (0.0, 0.0, 0.0)
    assert spec.gravity3 == (0.0, 0.0, -9.81)
    assert abs(sum(b.mass for b in spec.bodies) - (3.7 + 8.393 + 2.275 + 2 * 1.219 + 0.1879)) < 1e-12
    assert "wrist_3_link, merged with ee_link, tool0" in text


def test_panda_imports(tmp_path, capsys):
    out = tmp_path / "panda.yaml"
    code, _, stderr = _run(capsys, PANDA, "--tip", "panda_hand", "--gravity", "0,0,-9.80665",
                           "--name", "my-panda", "-o", out)
    assert code == 0, stderr
    assert "panda_finger_joint1' (prismatic) hangs off the chain" in stderr
    assert "panda_finger_joint2' (prismatic) hangs off the chain" in stderr
    spec = load_spec(out)
    assert spec.name == "my_panda" and len(spec.joints) == 7 and spec.gravity3[2] == -9.80665
    text = out.read_text()
    assert "panda_link7: panda_link8, panda_hand, panda_hand_tcp, panda_leftfinger" in text
    assert "--gravity=0,0,-9.80665" in text.splitlines()[0]


def test_names_become_identifiers(tmp_path):
    urdf = tmp_path / "odd.urdf"
    urdf.write_text("""<robot name="3-link arm">
  <link name="base"/>
  <link name="link-1"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01"/></inertial></link>
  <link name="LINK_1"><inertial><mass value="1"/><origin xyz="0.5 0 0" rpy="0.1 0.2 0.3"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.025" ixy="0.001"/></inertial></link>
  <link name="side"><inertial><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.001"/></inertial></link>
  <link name="tip"/>
  <joint name="int" type="continuous"><parent link="base"/><child link="link-1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.3"/></joint>
  <joint name="1j" type="revolute"><parent link="link-1"/><child link="LINK_1"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0" velocity="2"/></joint>
  <joint name="s" type="fixed"><parent link="LINK_1"/><child link="side"/><origin xyz="0 0.2 0"/></joint>
  <joint name="t" type="fixed"><parent link="LINK_1"/><child link="tip"/><origin xyz="1 0 0"/></joint>
</robot>""")
    robot = load_urdf(urdf)
    result = import_urdf(robot, tip="tip")
    spec = load_spec_text(result.text)
    assert spec.name == "n3_link_arm"
    assert [e.name for e in spec.chain] == ["base", "int_", "link_1", "n1j", "LINK_1_2"]
    assert spec.joints[0].lower_limit is None and spec.joints[0].axis == (1.0, 0.0, 0.0)
    assert spec.joints[1].torque_limit is None and spec.joints[1].velocity_limit == 2.0
    assert spec.bodies[-1].mass == 1.5 and result.merged["LINK_1"] == ["side", "tip"]


def test_rpy_round_trip():
    rng = np.random.default_rng(3)
    angles = [rng.uniform(-np.pi, np.pi, 3) for _ in range(200)]
    angles += [(a, s * np.pi / 2 + e, b) for a, b in rng.uniform(-3, 3, (20, 2))
               for s in (-1, 1) for e in (0.0, 1e-9, -3e-12)]
    angles += [(0.0, np.pi - 5e-12, 0.0), (np.pi, 0.0, np.pi), (0.0, -np.pi / 2, 0.0)]
    for rpy in angles:
        R = _rpy_matrix(rpy)
        assert np.abs(_rpy_matrix(matrix_rpy(R)) - R).max() < 2e-15


# -- (c) against Pinocchio ---------------------------------------------------------------------


class ChainDynamics:
    """The spec's chain held rigid (beams straight, q_e = 0) as one rigid link per joint in that
    joint's frame, and a world-frame Newton-Euler on it: an independent reading of the spec."""

    def __init__(self, spec):
        self.links = []         # (T from the previous joint's frame to this joint's, axis, m, s, I)
        T, mass = np.eye(4), [0.0, np.zeros(3), np.zeros((3, 3))]
        pending, p = None, spec.payload
        for entry in list(spec.chain) + [None]:
            if entry is None:       # the payload, in the last frame
                self._add(mass, T, p.mass, np.array(p.moment3), np.array(p.tensor))
            if isinstance(entry, Joint) or entry is None:
                if pending is not None:
                    self.links.append((*pending, *mass))
                if entry is None:
                    break
                pending = (T, np.array(entry.unit_axis))
                T, mass = np.eye(4), [0.0, np.zeros(3), np.zeros((3, 3))]
                continue
            m, s, I_o, offset, R_off = rigid_view(entry)
            self._add(mass, T, m, s, I_o)
            step = np.eye(4)
            step[:3, :3], step[:3, 3] = R_off, offset
            T = T @ step
        self.tip = T.copy()
        self.tip[:3, 3] += T[:3, :3] @ np.array(spec.end_effector.offset3)
        self.gravity = np.array(spec.gravity3)
        self.n = len(self.links)

    @staticmethod
    def _add(mass, T, m, s, I_o):
        R, p = T[:3, :3], T[:3, 3]
        S = R @ s
        mass[0] += m
        mass[1] = mass[1] + m * p + S
        P, Sx = skew(p), skew(S)
        mass[2] = mass[2] + R @ I_o @ R.T - m * P @ P - (P @ Sx + Sx @ P)

    def frames(self, q):
        out, R, p = [], np.eye(3), np.zeros(3)
        for (T, axis, *_), qi in zip(self.links, q):
            p = p + R @ T[:3, 3]
            R = R @ T[:3, :3] @ axis_rotation(axis, qi)
            out.append((R, p, R @ axis))
        return out

    def rnea(self, q, qd, qdd, gravity=True):
        frames = self.frames(q)
        w, dw = np.zeros(3), np.zeros(3)
        a = -self.gravity if gravity else np.zeros(3)
        p_prev, forces = np.zeros(3), []
        for (R, p, z), (_, _, m, s, I), qdi, qddi in zip(frames, self.links, qd, qdd):
            r = p - p_prev
            a = a + np.cross(dw, r) + np.cross(w, np.cross(w, r))
            w_new = w + z * qdi
            dw = dw + z * qddi + np.cross(w, z * qdi)
            w, p_prev = w_new, p
            S, Iw = R @ s, R @ I @ R.T
            F = m * a + np.cross(dw, S) + np.cross(w, np.cross(w, S))
            N = Iw @ dw + np.cross(w, Iw @ w) + np.cross(S, a)
            forces.append((F, N))
        tau, f, n = np.zeros(self.n), np.zeros(3), np.zeros(3)
        for i in reversed(range(self.n)):
            R, p, z = frames[i]
            if i + 1 < self.n:
                n = n + np.cross(frames[i + 1][1] - p, f)
            f, n = forces[i][0] + f, forces[i][1] + n
            tau[i] = z @ n
        return tau

    def mass_matrix(self, q):
        zero = np.zeros(self.n)
        return np.column_stack([self.rnea(q, zero, e, gravity=False) for e in np.eye(self.n)])

    def tip_transform(self, q):
        R, p, _ = self.frames(q)[-1]
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R @ self.tip[:3, :3], p + R @ self.tip[:3, 3]
        return T

    def jacobian(self, q):
        pe = self.tip_transform(q)[:3, 3]
        return np.vstack([np.column_stack([np.cross(z, pe - p) for _, p, z in self.frames(q)]),
                          np.column_stack([z for *_, z in self.frames(q)])])


@lru_cache(maxsize=None)
def pinocchio_of(robot):
    """(model, tip frame id) of Pinocchio's own import; the Panda's fingers locked at 0."""
    if robot == "ur5":
        model = pin.buildModelFromUrdf(str(UR5))
        return model, model.getFrameId("tool0")
    model = pin.buildModelFromUrdf(str(PANDA))
    fingers = [model.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(model, fingers, pin.neutral(model))
    return model, model.getFrameId("panda_hand")


def pinocchio_state(robot, q, qd):
    model, frame = pinocchio_of(robot)
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    g = pin.computeGeneralizedGravity(model, data, q)
    h = pin.nonLinearEffects(model, data, q, qd) - g
    pin.framesForwardKinematics(model, data, q)
    T = data.oMf[frame].homogeneous
    J = pin.computeFrameJacobian(model, data, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return M, h, g, T, J


def _close(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() <= TOLERANCE * max(1.0, np.abs(b).max())


CASES = {"ur5": (UR5, ["--tip", "tool0"]), "panda": (PANDA, ["--tip", "panda_hand"])}


def _states(n, count=20, seed=5):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n)) for _ in range(count)]


@pytest.mark.parametrize("robot", list(CASES))
def test_chain_equals_pinocchio(tmp_path, robot):
    urdf, options = CASES[robot]
    spec, _ = _imported(tmp_path, urdf, *options)
    chain = ChainDynamics(spec)
    for q, qd in _states(chain.n):
        M, h, g, T, J = pinocchio_state(robot, q, qd)
        zero = np.zeros(chain.n)
        g_spec = chain.rnea(q, zero, zero)
        assert _close(chain.mass_matrix(q), M)
        assert _close(g_spec, g)
        assert _close(chain.rnea(q, qd, zero) - g_spec, h)
        assert _close(chain.tip_transform(q), T)
        assert _close(chain.jacobian(q), J)


def test_flexible_ur5_keeps_the_kinematics(tmp_path):
    """With its beams straight the flexible UR5 is the UR5: the same tip pose and Jacobian, and
    the same total mass."""
    spec = load_spec(ROOT / "robot_specs/ur5_flexible.yaml")
    beams = {b.name: b for b in spec.beams}
    assert sorted(beams) == ["forearm_link", "upper_arm_link"]
    for b in beams.values():
        assert b.flexible.modes == 2 and b.bending_z.modes == 2 and b.torsion.modes == 1
    assert beams["upper_arm_link"].length == 0.425 and beams["forearm_link"].length == 0.39225
    chain = ChainDynamics(spec)
    rigid = ChainDynamics(_imported(tmp_path, UR5, "--tip", "tool0")[0])
    for q, qd in _states(chain.n, 10):
        _, _, _, T, J = pinocchio_state("ur5", q, qd)
        assert _close(chain.tip_transform(q), T) and _close(chain.jacobian(q), J)
    assert abs(sum(l[2] for l in chain.links) - sum(l[2] for l in rigid.links)) < 1e-12


def test_derived_flexible_ur5():
    """The derived flexible UR5 with its beams straight: Pinocchio's tip pose and J_theta, and
    the mass matrix of the chain with each beam a rigid uniform rod."""
    import flexarm

    spec = load_spec(ROOT / "robot_specs/ur5_flexible.yaml")
    model = flexarm.derive(spec)
    num = model.numeric()
    assert (model.nj, model.ne) == (6, 10)
    chain = ChainDynamics(spec)
    for theta, thetadot in _states(6, 5, seed=13):
        q = np.concatenate([theta, np.zeros(model.ne)])
        _, _, _, T, J = pinocchio_state("ur5", theta, thetadot)
        assert _close(num.tip_transform(q), T)
        assert _close(num.jacobians(q)[0], J)
        assert _close(num.mass_matrix(q)[:6, :6], chain.mass_matrix(theta))


def _reproduce_command(text):
    """The bundled spec's command with the URDF's path found as its comment says."""
    line = text.splitlines()[0]
    assert line.startswith("# Made by: flexarm import-urdf ")
    words = shlex.split(line[len("# Made by: "):].replace(
        '"$(python -c "import importlib.metadata as m; print(m.distribution(\'example-robot-data\')'
        ".locate_file('cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/"
        "ur5_robot.urdf'))\")\"", str(UR5)))
    return words


def test_bundled_ur5_is_what_its_command_writes(tmp_path):
    text = (ROOT / "robot_specs/ur5_flexible.yaml").read_text(encoding="utf-8")
    words = _reproduce_command(text)
    assert words[:3] == ["flexarm", "import-urdf", str(UR5)]
    out = tmp_path / "ur5_flexible.yaml"
    words[words.index("-o") + 1] = str(out)
    assert main(words[1:]) == 0

    def body(t):
        return [l for l in t.splitlines() if not l.startswith("#")]
    assert body(out.read_text(encoding="utf-8")) == body(text)


# -- derived models (flexarm.derive), once it models spatial arms -------------------------------


@lru_cache(maxsize=None)
def derived(robot):
    """(numeric model, reason it is not there)."""
    import flexarm
    from tempfile import TemporaryDirectory

    urdf, options = CASES[robot]
    with TemporaryDirectory() as folder:
        out = Path(folder) / "spec.yaml"
        assert main(["import-urdf", str(urdf), *options, "-o", str(out)]) == 0
        spec = load_spec(out)
    model = flexarm.derive(spec)
    return model, model.numeric()


@pytest.mark.parametrize("robot", list(CASES))
def test_derived_model_equals_pinocchio(robot):
    model, num = derived(robot)
    assert model.ne == 0
    for q, qd in _states(model.n, 10, seed=9):
        M, h, g, T, J = pinocchio_state(robot, q, qd)
        assert _close(num.mass_matrix(q), M)
        assert _close(num.bias(q, qd), h)
        assert _close(num.gravity(q), g)
        assert _close(num.tip_transform(q), T)
        J_theta, J_e = num.jacobians(q)
        assert J_e.shape == (6, 0) and _close(J_theta, J)


PIN_ORDER = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def test_ur5_regressor_equals_pinocchio():
    model, num = derived("ur5")
    pmodel, _ = pinocchio_of("ur5")
    data = pmodel.createData()
    names = list(model.parameter_names)
    rng = np.random.default_rng(11)
    for _ in range(10):
        theta, thetadot, a = (rng.uniform(-np.pi, np.pi, 6), rng.uniform(-2, 2, 6),
                              rng.uniform(-3, 3, 6))
        Y = num.rigid_regressor(theta, thetadot, thetadot, a)
        assert _close(Y @ num.parameter_values, pin.rnea(pmodel, data, theta, thetadot, a))
        Y_pin = pin.computeJointTorqueRegressor(pmodel, data, theta, thetadot, a)
        for i in range(6):
            cols = [names.index(f"link{i + 1}.{p}") for p in PIN_ORDER]
            assert _close(Y[:, cols], Y_pin[:, 10 * i:10 * i + 10])


MIMIC_URDF = """<robot name="m">
  <link name="base"/>
  <link name="a"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="2"/>
    <mimic joint="j1" multiplier="1"/></joint>
</robot>
"""


def test_a_mimic_joint_is_imported_as_an_independent_joint_with_a_warning(tmp_path, capsys):
    urdf = tmp_path / "mimic.urdf"
    urdf.write_text(MIMIC_URDF)
    out = tmp_path / "mimic.yaml"
    assert main(["import-urdf", str(urdf), "--tip", "b", "-o", str(out)]) == 0
    assert "joint 'j2' mimics 'j1' in the URDF: imported as an independent joint" in capsys.readouterr().err
    spec = load_spec(out)
    assert [j.name for j in spec.joints] == ["j1", "j2"]
    assert spec.joints[1].lower_limit == -1.0 and spec.joints[1].torque_limit == 10.0
