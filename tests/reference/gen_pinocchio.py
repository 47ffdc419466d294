#!/usr/bin/env python3
"""Independent reference vectors for the firmware's RRP (seed Ex. 1) and RP (seed Ex. 3) models.

The robots are built with Pinocchio's own rigid-body machinery (``pinocchio.Model``,
``addJoint``, ``appendBodyToJoint``, ``SE3`` placements, ``Inertia``) from the *geometry* of the
seed (DH table, link COMs and inertias), never from the seed's closed-form M, c, g, J, A, lambda.
The quantities are then obtained from Pinocchio's algorithms (CRBA, RNEA, potential energy,
frame Jacobians, classical accelerations) and the constrained dynamics of Ex. 3 from the KKT
system solved with numpy (cross-checked against ``pinocchio.forwardDynamics``).

Outputs (f64, JSON, in this directory):
  rrp_pinocchio.json  RRP arm: random params and states -> M, c, g, U, p, J; plus "cli_cases"
                      (firmware default params and a few TOML param sets at the state the
                      host-sim CLI test uses).
  rp_pinocchio.json   RP arm on the guide x + y = L: states on the guide, random tau ->
                      M, c, A, Adot qd, KKT qdd and lambda.

Re-run (deterministic, seeded):  python3 tests/reference/gen_pinocchio.py
CI does not run this script; the JSON files are committed.
"""

import json
import math
import pathlib
import platform
import sys

import numpy as np
import pinocchio as pin

SEED = 20260612
N_CASES = 50
HERE = pathlib.Path(__file__).resolve().parent

# --------------------------------------------------------------------------------------------
# Small SE3 helpers (DH building blocks)
# --------------------------------------------------------------------------------------------


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def se3_rot_x(a):
    return pin.SE3(rot_x(a), np.zeros(3))


def se3_rot_z(a):
    return pin.SE3(rot_z(a), np.zeros(3))


def se3_trans(x, y, z):
    return pin.SE3(np.eye(3), np.array([x, y, z], dtype=float))


def dh_homogeneous(alpha, a, d, theta):
    """A_i = RotZ(theta) TransZ(d) TransX(a) RotX(alpha) as a 4x4 matrix (plain numpy)."""
    return (
        se3_rot_z(theta) * se3_trans(0.0, 0.0, d) * se3_trans(a, 0.0, 0.0) * se3_rot_x(alpha)
    ).homogeneous


# --------------------------------------------------------------------------------------------
# RRP arm (seed Ex. 1, Table 1)
# --------------------------------------------------------------------------------------------

# Table 1 of the seed: (alpha_i, a_i, d_i, theta_i, joint type). The variable is theta (R) or d (P).
def rrp_dh_table(L):
    return [
        (0.0, L, 0.0, None, "R"),  # i = 1: theta1 = q1
        (math.pi / 2.0, 0.0, 0.0, None, "R"),  # i = 2: theta2 = q2
        (0.0, 0.0, None, 0.0, "P"),  # i = 3: d3 = q3
    ]


def dh_split(alpha, a, d, theta, kind):
    """Split A_i into (head, tail) constant SE3 around the joint motion.

    A_i = head * Joint(q_i) * tail, with Joint = RotZ(q) (revolute) or TransZ(q) (prismatic).
    Revolute: RotZ(q) TransZ(d) TransX(a) RotX(alpha) -> head = I, tail = TransZ(d) TransX(a) RotX(alpha).
    Prismatic: RotZ(theta) TransZ(q) TransX(a) RotX(alpha) -> head = RotZ(theta), tail = TransX(a) RotX(alpha).
    """
    if kind == "R":
        head = pin.SE3.Identity()
        tail = se3_trans(0.0, 0.0, d) * se3_trans(a, 0.0, 0.0) * se3_rot_x(alpha)
    else:
        head = se3_rot_z(theta)
        tail = se3_trans(a, 0.0, 0.0) * se3_rot_x(alpha)
    return head, tail


def build_rrp(p, other):
    """Pinocchio model of the RRP arm; returns (model, frame id of P).

    p: dict with TOML keys (L, m1, m2, m3, dc1, dc2, dc3, Ic1, Ic2, Ic3, g0).
    other: the diagonal inertia entries that must not matter for planar motion
           (link 1: xx, yy in frame 1; links 2, 3: xx, zz in frames 2, 3).
    Pinocchio joint i sits at DH frame i-1 (moving about/along z_{i-1}); the constant tail of
    A_{i-1} goes into the placement of joint i, and the tail of A_i places DH frame i (the body
    frame of link i) on joint i.
    """
    L = p["L"]
    model = pin.Model()
    model.name = "rrp"
    model.gravity = pin.Motion(np.array([0.0, -p["g0"], 0.0]), np.zeros(3))  # seed: 0g = (0,-g,0)
    table = rrp_dh_table(L)
    # Link COMs in their own DH frame (seed, Part a) and rotational inertias at the COM.
    coms = [
        np.array([-L + p["dc1"], 0.0, 0.0]),
        np.array([0.0, 0.0, -p["dc2"]]),
        np.array([0.0, 0.0, -p["dc3"]]),
    ]
    inertias = [
        np.diag([other["I1xx"], other["I1yy"], p["Ic1"]]),  # Ic1 = 1I_1,zz
        np.diag([other["I2xx"], p["Ic2"], other["I2zz"]]),  # Ic2 = 2I_2,yy
        np.diag([other["I3xx"], p["Ic3"], other["I3zz"]]),  # Ic3 = 3I_3,yy
    ]
    masses = [p["m1"], p["m2"], p["m3"]]
    parent = 0
    prev_tail = pin.SE3.Identity()  # base frame = DH frame 0
    tail = prev_tail
    for i, (alpha, a, d, theta, kind) in enumerate(table):
        head, tail = dh_split(alpha, a, d, theta, kind)
        joint_model = pin.JointModelRZ() if kind == "R" else pin.JointModelPZ()
        jid = model.addJoint(parent, joint_model, prev_tail * head, f"joint{i + 1}")
        body = pin.Inertia(masses[i], coms[i], inertias[i])
        model.appendBodyToJoint(jid, body, tail)  # body frame = DH frame i
        parent, prev_tail = jid, tail
    # End-effector P = origin of DH frame 3.
    fid = model.addFrame(pin.Frame("P", parent, tail, pin.FrameType.OP_FRAME))
    return model, fid


def rrp_quantities(model, fid, q, qd):
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    nle = pin.nonLinearEffects(model, data, q, qd).copy()
    c = nle - g
    C = pin.computeCoriolisMatrix(model, data, q, qd)
    assert np.allclose(C @ qd, c, rtol=1e-12, atol=1e-12), "Coriolis matrix and RNEA disagree"
    U = pin.computePotentialEnergy(model, data, q)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    pos = data.oMf[fid].translation.copy()
    pin.computeJointJacobians(model, data, q)
    J6 = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return {
        "M": M,
        "c": c,
        "g": g,
        "U": float(U),
        "p": pos[:2],
        "p_z": float(pos[2]),
        "J": J6[:2, :],
        "J_z_and_angular": J6[2:, :],
    }


def rrp_dh_position(p, q):
    """Position of P from the plain DH product (independent of the Pinocchio tree)."""
    T = np.eye(4)
    for (alpha, a, d, theta, kind), qi in zip(rrp_dh_table(p["L"]), q):
        if kind == "R":
            T = T @ dh_homogeneous(alpha, a, d, qi)
        else:
            T = T @ dh_homogeneous(alpha, a, qi, theta)
    return T[:3, 3]


def draw_rrp_params(rng):
    L = rng.uniform(0.3, 1.5)
    return {
        "L": L,
        "m1": rng.uniform(1.0, 25.0),
        "m2": rng.uniform(0.5, 10.0),
        "m3": rng.uniform(0.3, 8.0),
        "dc1": rng.uniform(0.05, 1.0) * L,  # COM of link 1 between the joint-1 axis and O1
        "dc2": rng.uniform(0.0, 0.5),
        "dc3": rng.uniform(0.0, 0.8),
        "Ic1": rng.uniform(0.01, 2.0),
        "Ic2": rng.uniform(0.005, 1.0),
        "Ic3": rng.uniform(0.005, 1.0),
        "g0": rng.uniform(9.78, 9.83),
    }


def draw_other_inertias(rng):
    return {k: rng.uniform(0.01, 3.0) for k in ("I1xx", "I1yy", "I2xx", "I2zz", "I3xx", "I3zz")}


def draw_rrp_state(rng):
    q = np.array([rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi), rng.uniform(-0.5, 2.0)])
    qd = rng.uniform(-2.0, 2.0, size=3)
    return q, qd


def rrp_case(rng, p, q, qd):
    other = draw_other_inertias(rng)
    model, fid = build_rrp(p, other)
    out = rrp_quantities(model, fid, q, qd)
    # Self-checks of the set-up (not of the seed's formulas):
    # 1) P from Pinocchio's tree equals P from the plain DH product of Table 1, and stays in z = 0.
    assert np.allclose(out["p"], rrp_dh_position(p, q)[:2], atol=1e-12)
    assert abs(out["p_z"]) < 1e-12 and np.allclose(out["J_z_and_angular"][[0, 1, 2]], 0.0, atol=1e-12)
    # 2) Planar motion: the other diagonal inertia entries must not matter.
    model2, fid2 = build_rrp(p, draw_other_inertias(rng))
    out2 = rrp_quantities(model2, fid2, q, qd)
    for key in ("M", "c", "g", "U", "p", "J"):
        assert np.allclose(out[key], out2[key], rtol=1e-12, atol=1e-12), f"{key} depends on off-plane inertia"
    # 3) g is the gradient of U (central differences).
    h = 1e-6
    grad = np.zeros(3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        grad[k] = (rrp_quantities(model, fid, q + e, qd)["U"] - rrp_quantities(model, fid, q - e, qd)["U"]) / (2 * h)
    assert np.allclose(grad, out["g"], rtol=1e-6, atol=1e-6), (grad, out["g"])
    return {
        "params": p,
        "off_plane_inertia": other,
        "q": q.tolist(),
        "qd": qd.tolist(),
        "M": out["M"].tolist(),
        "c": out["c"].tolist(),
        "g": out["g"].tolist(),
        "U": out["U"],
        "p": out["p"].tolist(),
        "J": out["J"].tolist(),
    }


# State used by host-sim/tests/cli_model_refs.rs (the brief's command line).
CLI_Q = np.array([0.3, -0.7, 0.9])
CLI_QD = np.array([0.2, 0.1, -0.4])


def firmware_default_rrp_params():
    """Defaults of `firmware::model::rrp::RrpParams::default()` (the host-sim CLI's defaults too).

    Copied here by hand from firmware/src/model/rrp.rs so that the CLI test needs no Python. If
    the defaults change, update FIRMWARE_RRP_DEFAULTS and re-run this script: until then
    host-sim/tests/cli_model_refs.rs fails, as it checks RrpParams::default() against the
    `defaults` case.
    """
    return dict(FIRMWARE_RRP_DEFAULTS)


FIRMWARE_RRP_DEFAULTS = {
    "L": 0.5,
    "m1": 10.0,
    "m2": 2.0,
    "m3": 1.0,
    "dc1": 0.25,
    "dc2": 0.1,
    "dc3": 0.2,
    "Ic1": 0.3,
    "Ic2": 0.05,
    "Ic3": 0.02,
    "g0": 9.81,
}


def gen_rrp(rng):
    cases = [rrp_case(rng, draw_rrp_params(rng), *draw_rrp_state(rng)) for _ in range(N_CASES)]
    cli_cases = [dict(rrp_case(rng, firmware_default_rrp_params(), CLI_Q, CLI_QD), name="defaults")]
    for k in range(3):
        p = draw_rrp_params(rng)
        p["g0"] = 9.81 if k == 0 else p["g0"]
        cli_cases.append(dict(rrp_case(rng, p, CLI_Q, CLI_QD), name=f"toml{k + 1}"))
    return {"cases": cases, "cli_cases": cli_cases}


# --------------------------------------------------------------------------------------------
# RP arm on the guide x + y = L (seed Ex. 3), horizontal plane
# --------------------------------------------------------------------------------------------


def build_rp(p, other):
    """Pinocchio model of the RP arm: joint 1 RZ at the origin, joint 2 PX along the rotated x.

    Link 1: inertia I1 about the joint-1 axis, COM on the axis (its mass is arbitrary: it cannot
    matter). Link 2: mass m2, COM at (q2 - d) from the axis, i.e. at -d along x of joint 2's frame,
    inertia I2 about its COM. End-effector: origin of joint 2's frame (distance q2 from the axis).
    Gravity is vertical (-z), so the horizontal motion feels none of it (checked).
    """
    model = pin.Model()
    model.name = "rp"
    model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81]), np.zeros(3))
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    model.appendBodyToJoint(
        j1, pin.Inertia(other["m1"], np.zeros(3), np.diag([other["I1xx"], other["I1yy"], p["I1"]])), pin.SE3.Identity()
    )
    j2 = model.addJoint(j1, pin.JointModelPX(), pin.SE3.Identity(), "joint2")
    model.appendBodyToJoint(
        j2,
        pin.Inertia(p["m2"], np.array([-p["d"], 0.0, 0.0]), np.diag([other["I2xx"], other["I2yy"], p["I2"]])),
        pin.SE3.Identity(),
    )
    fid = model.addFrame(pin.Frame("EE", j2, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    return model, fid


def rp_quantities(model, fid, q, qd, tau):
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    assert np.allclose(g, 0.0, atol=1e-12), "horizontal robot must feel no gravity"
    c = pin.nonLinearEffects(model, data, q, qd).copy() - g
    pin.computeJointJacobians(model, data, q)
    pin.forwardKinematics(model, data, q, qd, np.zeros(2))
    pin.updateFramePlacements(model, data)
    pos = data.oMf[fid].translation.copy()
    J6 = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    ones = np.array([1.0, 1.0])
    A = ones @ J6[:2, :]  # h(q) = x + y - L  ->  A = dh/dq = (1 1) J_p
    acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    adot_qd = float(ones @ acc.linear[:2])  # d/dt(A) qd = (1 1) (classical acc. with qdd = 0)
    # KKT, seed (12): M qdd + c = tau + A^T lambda, A qdd + Adot qd = 0
    K = np.zeros((3, 3))
    K[:2, :2] = M
    K[:2, 2] = A
    K[2, :2] = A
    rhs = np.concatenate([tau - c, [-adot_qd]])
    sol = np.linalg.solve(K, rhs)
    qdd, lam = sol[:2], -sol[2]
    assert np.allclose(M @ qdd + c, tau + A * lam, atol=1e-10)
    assert abs(A @ qdd + adot_qd) < 1e-10
    # Cross-check with Pinocchio's own constrained forward dynamics (same KKT form).
    data2 = model.createData()
    qdd_pin = pin.forwardDynamics(model, data2, q, qd, tau, A.reshape(1, 2), np.array([adot_qd]), 0.0)
    assert np.allclose(qdd_pin, qdd, rtol=1e-9, atol=1e-9), (qdd_pin, qdd)
    return {"M": M, "c": c, "A": A, "adot_qd": adot_qd, "qdd": qdd, "lambda": float(lam), "pos": pos}


def draw_rp_params(rng):
    return {
        "I1": rng.uniform(0.05, 2.0),
        "I2": rng.uniform(0.01, 1.0),
        "m2": rng.uniform(0.5, 10.0),
        "d": rng.uniform(0.05, 0.6),
        "L": rng.uniform(0.3, 1.5),
    }


def rp_case(rng):
    p = draw_rp_params(rng)
    other = {k: rng.uniform(0.01, 3.0) for k in ("m1", "I1xx", "I1yy", "I2xx", "I2yy")}
    model, fid = build_rp(p, other)
    # On the guide: sin q1 + cos q1 = sqrt(2) sin(q1 + pi/4) >= 0.3 keeps q2 = L / (s + c) bounded.
    while True:
        q1 = rng.uniform(-math.pi / 4.0, 3.0 * math.pi / 4.0)
        s = math.sin(q1) + math.cos(q1)
        if s >= 0.3:
            break
    q = np.array([q1, p["L"] / s])
    # qd in the null space of A (computed numerically from Pinocchio's Jacobian)
    A0 = rp_quantities(model, fid, q, np.zeros(2), np.zeros(2))["A"]
    n = np.array([A0[1], -A0[0]]) / np.linalg.norm(A0)
    qd = rng.uniform(-1.5, 1.5) * n
    tau = rng.uniform(-10.0, 10.0, size=2)
    out = rp_quantities(model, fid, q, qd, tau)
    assert abs(out["pos"][0] + out["pos"][1] - p["L"]) < 1e-12, "state is not on the guide"
    assert abs(out["A"] @ qd) < 1e-12
    # Off-plane entries and m1 must not matter.
    other2 = {k: rng.uniform(0.01, 3.0) for k in other}
    out2 = rp_quantities(*build_rp(p, other2), q, qd, tau)
    for key in ("M", "c", "A", "adot_qd", "qdd", "lambda"):
        assert np.allclose(out[key], out2[key], rtol=1e-12, atol=1e-12), f"{key} depends on off-plane inertia"
    return {
        "params": p,
        "off_plane_inertia": other,
        "q": q.tolist(),
        "qd": qd.tolist(),
        "tau": tau.tolist(),
        "M": out["M"].tolist(),
        "c": out["c"].tolist(),
        "A": out["A"].tolist(),
        "adot_qd": out["adot_qd"],
        "qdd": out["qdd"].tolist(),
        "lambda": out["lambda"],
    }


def gen_rp(rng):
    return {"cases": [rp_case(rng) for _ in range(N_CASES)]}


# --------------------------------------------------------------------------------------------


def header(description):
    return {
        "generator": "tests/reference/gen_pinocchio.py",
        "description": description,
        "pinocchio_version": pin.__version__,
        "numpy_version": np.__version__,
        "python_version": platform.python_version(),
        "seed": SEED,
        "units": "SI (m, kg, kg m^2, rad, s, N, N m)",
    }


def write(name, doc):
    path = HERE / name
    path.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {path} ({len(doc['cases'])} cases)", file=sys.stderr)


def main():
    rng = np.random.default_rng(SEED)
    rrp = gen_rrp(rng)
    write(
        "rrp_pinocchio.json",
        dict(
            header(
                "RRP arm of seed Ex. 1 built from DH Table 1 in Pinocchio. M = crba, c = nonLinearEffects - "
                "computeGeneralizedGravity, g = computeGeneralizedGravity, U = computePotentialEnergy, p = (x, y) "
                "of the origin of DH frame 3, J = rows x, y of its LOCAL_WORLD_ALIGNED linear Jacobian. "
                "Params use the TOML keys. cli_cases: the state q = (0.3, -0.7, 0.9), qd = (0.2, 0.1, -0.4) "
                "with the firmware default params ('defaults') and random params ('toml*')."
            ),
            **rrp,
        ),
    )
    rp = gen_rp(rng)
    write(
        "rp_pinocchio.json",
        dict(
            header(
                "RP arm of seed Ex. 3 (horizontal) in Pinocchio, states on the guide x + y = L with qd in ker A. "
                "M = crba, c = nonLinearEffects, A = (1 1) J_p, adot_qd = (1 1) classical EE acceleration at "
                "qdd = 0; qdd and lambda solve [M A^T; A 0][qdd; -lambda] = [tau - c; -adot_qd] "
                "(seed (12): M qdd + c = tau + A^T lambda)."
            ),
            **rp,
        ),
    )


if __name__ == "__main__":
    main()
