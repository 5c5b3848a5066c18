"""Added mass and its Coriolis term (docs/hydro.md, section 7) on the real DART world, against
analytic references: the robots are tests/data/robots/added_mass_*.urdf."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uwscene import hydro
from uwscene.errors import Diagnostics
from uwscene.physics_dart import PhysicsWorld
from uwscene.resolve import Resolver
from uwscene.robot import load_robot
from uwscene.scene import OceanState, Scene, SimParams, Vehicle

DATA = Path(__file__).resolve().parent / "data" / "robots"
G = 9.81

TOL_ACCEL_REL = 0.01        # (a), (b): acceleration against F / (m + m_a)
TOL_ENERGY_REL = 0.01       # (c): kinetic energy with added mass over 60 s
TOL_MUNK_REL = 0.01         # (d): yaw acceleration from the Munk moment
TOL_EXACT = 1e-9            # pure math identities


def world(robot: str, **veh) -> PhysicsWorld:
    spec = load_robot(DATA / robot, Resolver(DATA), Diagnostics())
    scene = Scene(path=Path("/nonexistent/test.xml"), ocean=OceanState(ocean_surface_height=0.0),
                  sim=SimParams(), vehicles=(Vehicle(spec.name, robot, position=(0, 0, -20), **veh),))
    return PhysicsWorld(scene, {spec.name: spec}, diag=Diagnostics())


def set_body_velocity(pw: PhysicsWorld, v_body, w_body) -> None:
    """Give the base link a velocity in its own frame, whatever DART's free-joint convention:
    through the body Jacobian, then snapshot/restore to re-read the state buffers."""
    (name,) = pw.entities
    skel = pw.world.getSkeleton(name)
    body = skel.getBodyNode(0)
    J = body.getJacobian(body)                     # [w; v] of the link origin, link frame
    skel.setVelocities(np.linalg.solve(J, np.r_[w_body, v_body]))
    pw.restore(pw.snapshot())


def test_a_buoyant_sphere_accelerates_with_added_mass():
    pw = world("added_mass_sphere.urdf")
    m, m_a, comp = 10.0, 0.5 * 1000.0 * 0.012, 1.2
    expected = (comp - 1.0) * m * G / (m + m_a)              # (B - W) / (m + m_a)
    n = 10
    pw.step(n)
    a = pw.entity_state("am_sphere").v_world[2] / (n * pw.dt)
    assert a == pytest.approx(expected, rel=TOL_ACCEL_REL)
    assert abs(a - (comp - 1.0) * G) > 0.3 * expected        # far from the bare (B - W) / m


def test_b_neutral_body_pushed_accelerates_at_f_over_m_plus_ma():
    pw = world("added_mass_neutral.urdf", orientation=(0.0, 0.0, 0.6))
    m, m_a, F = 10.0, 10.0, 20.0
    pw.apply_control("am_neutral", np.array([F, 0, 0, 0, 0, 0.0]))   # base-link frame, surge
    seconds = 1.0
    pw.step(int(round(seconds / pw.dt)))
    st = pw.entity_state("am_neutral")
    assert st.v_body[0] / seconds == pytest.approx(F / (m + m_a), rel=TOL_ACCEL_REL)
    assert np.linalg.norm(st.v_body[1:]) < 1e-6 and np.linalg.norm(st.w_body) < 1e-6


def _kinetic(st, M_rb, MA) -> float:
    nu = np.r_[st.v_body, st.w_body]
    return 0.5 * nu @ (M_rb + MA) @ nu


def test_c_light_body_stays_bounded_and_keeps_its_energy():
    pw = world("added_mass_light.urdf")
    spec = load_robot(DATA / "added_mass_light.urdf", Resolver(DATA), Diagnostics())
    lk = spec.link("base_link")
    MA = hydro.added_mass_matrix(lk.hydro)
    M_rb = np.diag([1.0, 1.0, 1.0, lk.inertial.ixx, lk.inertial.iyy, lk.inertial.izz])
    assert np.diag(MA)[:3].min() / 1.0 >= 10.0                 # m_a / m >= 10
    # the Munk moments pass translational energy into the small moments; at these speeds the
    # rotation stays near 1 rad/s, where DART's own explicit step keeps a rigid body's energy
    # (measured without added mass: 0.3 %/s at 5 rad/s, so faster tumbling would test DART)
    set_body_velocity(pw, (0.1, 0.04, -0.02), (0.3, -0.4, 0.5))
    K0 = _kinetic(pw.entity_state("am_light"), M_rb, MA)
    worst = 0.0
    for _ in range(60):                                        # 60 s, checked every second
        pw.step(1000)
        st = pw.entity_state("am_light")
        assert np.all(np.isfinite(st.v_body)) and np.linalg.norm(st.w_body) < 10.0
        worst = max(worst, abs(_kinetic(st, M_rb, MA) / K0 - 1.0))
    assert worst < TOL_ENERGY_REL, worst


def test_d_munk_moment_turns_an_elongated_body_broadside():
    pw = world("added_mass_spheroid.urdf", orientation=(0.3, -0.2, 0.9))
    A11, A22, A66, Izz = 5.0, 45.0, 4.0, 10.4
    u, v = 1.0, 0.2                                            # angle of attack atan(v/u) = 11 deg
    set_body_velocity(pw, (u, v, 0.0), (0.0, 0.0, 0.0))
    MA = np.diag([A11, A22, 45.0, 0.0, 4.0, 4.0])
    nu = np.array([u, v, 0, 0, 0, 0.0])
    munk = -(hydro.added_mass_coriolis(MA, nu) @ nu)[5]        # the water's yaw moment
    assert munk == pytest.approx((A11 - A22) * u * v, abs=TOL_EXACT)   # -8 N m: destabilising
    n = 10
    pw.step(n)
    wdot = pw.entity_state("am_spheroid").w_body[2] / (n * pw.dt)
    assert wdot < 0.0
    assert wdot == pytest.approx(munk / (Izz + A66), rel=TOL_MUNK_REL)


def test_coriolis_matrix_is_kirchhoff_and_skew():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(6, 6))
    MA = X @ X.T
    nu = rng.normal(size=6)
    C = hydro.added_mass_coriolis(MA, nu)
    p, h = (MA @ nu)[:3], (MA @ nu)[3:]
    v, w = nu[:3], nu[3:]
    assert np.allclose(C @ nu, np.r_[np.cross(w, p), np.cross(w, h) + np.cross(v, p)], atol=TOL_EXACT)
    assert np.allclose(C, -C.T, atol=TOL_EXACT)                # symmetric M_A: C_A skew, no power


def test_correction_reproduces_the_augmented_solve():
    """tau_extra makes M a = rhs + tau_extra hold for the a of the equations with added mass,
    written out here for two links in a current."""
    rng = np.random.default_rng(4)
    n, k = 7, 2
    X = rng.normal(size=(n, n))
    M = X @ X.T + n * np.eye(n)
    Y = rng.normal(size=(k, 6, 6))
    MA = Y @ np.transpose(Y, (0, 2, 1))
    J, dJ = rng.normal(size=(k, 6, n)), rng.normal(size=(k, 6, n))
    R = np.array([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(k)])
    dq, rhs, cur = rng.normal(size=n), rng.normal(size=n), rng.normal(size=3)
    a = np.linalg.solve(M, rhs + hydro.added_mass_correction(M, rhs, dq, J, dJ, R, MA, cur))
    lhs = M @ a
    for i in range(k):
        cb = R[i].T @ cur
        nu = J[i] @ dq - np.r_[cb, 0, 0, 0]                     # relative to the water
        nu_dot = J[i] @ a + dJ[i] @ dq + np.r_[np.cross(nu[3:], cb), 0, 0, 0]
        lhs += J[i].T @ (MA[i] @ nu_dot + hydro.added_mass_coriolis(MA[i], nu) @ nu)
    assert np.allclose(lhs, rhs, atol=TOL_EXACT * 1e3)


# ---------------------------------------------------------------- the compiled hook against DART
ROBOTS = Path(__file__).resolve().parents[1] / "robots"
TOL_DART_REL = 1e-9         # our M, c and Jacobians against DART's: rounding only


def arm_world(extra_added_mass: dict | None = None, prismatic: str | None = None):
    """The project's g500_arm in a current, in a random state (pose, twist, joints), its
    `extra_added_mass` {link: (6,6)} added to the links' hydro, the joint `prismatic` made a
    prismatic one."""
    import dataclasses
    spec = load_robot(ROBOTS / "g500" / "g500_arm.xacro", Resolver(ROBOTS), Diagnostics())
    if prismatic:
        spec = dataclasses.replace(spec, joints=tuple(
            dataclasses.replace(j, type="prismatic") if j.name == prismatic else j for j in spec.joints))
    links = []
    for lk in spec.links:
        if extra_added_mass and lk.name in extra_added_mass:
            lk = dataclasses.replace(lk, hydro=dataclasses.replace(
                lk.hydro, added_mass=tuple(np.ravel(extra_added_mass[lk.name]))))
        links.append(lk)
    spec = dataclasses.replace(spec, links=tuple(links))
    scene = Scene(path=Path("/nonexistent/test.xml"), ocean=OceanState(ocean_surface_height=0.0),
                  sim=SimParams(), vehicles=(Vehicle(spec.name, "g500_arm.xacro", position=(0, 0, -20)),))
    pw = PhysicsWorld(scene, {spec.name: spec}, diag=Diagnostics())
    skel = pw.world.getSkeleton(spec.name)
    rng = np.random.default_rng(7)
    q = skel.getPositions()
    q[:3] = rng.normal(size=3) * 0.5
    q[6:] = rng.uniform(-0.4, 0.4, size=len(q) - 6)
    skel.setPositions(q)
    skel.setVelocities(rng.normal(size=len(q)) * 0.5)
    pw.set_current((0.1, -0.2, 0.05))
    pw.apply_control(spec.name, np.array([5.0, -3, 8, 0, 1, -2]), rng.normal(size=len(q) - 6))
    pw.restore(pw.snapshot())          # re-read the state and the FK
    return pw, skel, spec


def test_compiled_mass_matrix_coriolis_and_free_root_jacobian_are_darts():
    from uwscene.physics_kernels import added_mass_views, entity_dynamics, free_root_jacobian
    pw, skel, spec = arm_world()
    (am,) = pw._am                          # the g500's hull (robots/g500: its added mass)
    n, k, nbe = skel.getNumDofs(), 1, skel.getNumBodyNodes()
    entity_dynamics(pw._fbuf, pw._ibuf, am.ebuf, am.eibuf)
    M, c, *_ = added_mass_views(am.ebuf, n, k, nbe)
    assert np.allclose(M, skel.getMassMatrix(), rtol=0, atol=TOL_DART_REL * np.abs(skel.getMassMatrix()).max())
    c_dart = skel.getCoriolisAndGravityForces()
    assert np.allclose(c, c_dart, rtol=0, atol=TOL_DART_REL * np.abs(c_dart).max())
    body = skel.getBodyNode(0)
    cob = np.asarray(spec.link("base_link").hydro.cob, float)
    J, dJ = np.zeros((6, n)), np.zeros((6, n))
    free_root_jacobian(pw._R[0], pw._w[0], cob, J, dJ)
    ff = [3, 4, 5, 0, 1, 2]                 # DART's [w; v] rows -> [v; w]
    assert np.allclose(J, skel.getJacobian(body, cob)[ff], rtol=0, atol=TOL_DART_REL)
    # DART's spatial derivative is another matrix with the same product on the velocities (its
    # columns differ where its spatial and our world-frame velocity rates differ): the
    # correction uses only dJ dq, and a finite difference of J(q) along dq gives ours
    bias_dart = skel.getJacobianSpatialDeriv(body, cob)[ff] @ skel.getVelocities()
    assert np.allclose(dJ @ skel.getVelocities(), bias_dart, rtol=0, atol=TOL_DART_REL * np.abs(bias_dart).max())
    J0, h = J.copy(), 1e-7
    skel.integratePositions(h)
    fd = (skel.getJacobian(body, cob)[ff] - J0) / h
    assert np.allclose(dJ, fd, rtol=0, atol=1e-5)              # first-order difference: O(h |w|^2)


def test_compiled_hook_is_the_reference_correction_with_an_arm_link():
    """The compiled step's forces on the g500_arm (hull: analytic Jacobian; forearm given added
    mass: DART's Jacobian), as the state read (arm_world's restore) left them, equal gen +
    hydro.added_mass_correction of DART's own system."""
    MA_arm = np.diag([2.0, 3.0, 4.0, 0.01, 0.02, 0.03])
    pw, skel, spec = arm_world({"forearm": MA_arm})
    (am,) = pw._am
    n = skel.getNumDofs()
    damping = np.array([skel.getDof(d).getDampingCoefficient() for d in range(n)])
    gen, dq = pw._gen[:n].copy(), skel.getVelocities()
    Mdt = skel.getMassMatrix() + np.diag(pw.dt * damping)
    rhs = gen - skel.getCoriolisAndGravityForces() - damping * dq
    ff = [3, 4, 5, 0, 1, 2]
    Js, dJs, Rs, MAs = [], [], [], []
    for link, MA in (("base_link", hydro.added_mass_matrix(spec.link("base_link").hydro)), ("forearm", MA_arm)):
        i = [skel.getBodyNode(j).getName() for j in range(skel.getNumBodyNodes())].index(link)
        body, cob = skel.getBodyNode(i), np.asarray(spec.link(link).hydro.cob, float)
        Js.append(skel.getJacobian(body, cob)[ff])
        dJs.append(skel.getJacobianSpatialDeriv(body, cob)[ff])
        Rs.append(pw._R[i].copy())
        MAs.append(MA)
    expected = gen + hydro.added_mass_correction(Mdt, rhs, dq, np.array(Js), np.array(dJs), np.array(Rs),
                                                 np.array(MAs), np.array([0.1, -0.2, 0.05]))
    assert np.abs(expected - gen).max() > 1.0                  # the correction is not negligible here
    assert np.allclose(am.out, expected, rtol=0, atol=TOL_DART_REL * np.abs(expected).max())


def paths_agree(pw, am, n: int, fast_path: int) -> np.ndarray:
    """The entity's forces by `fast_path` and by the general solve (physics_kernels' entry
    point), held equal to rounding; returns the fast ones."""
    from uwscene.physics_kernels import AM_GENERAL, AM_PATH, added_mass_forces, added_mass_forces_path
    assert am.eibuf[AM_PATH] == fast_path                       # the path the step takes
    added_mass_forces(pw._fbuf, pw._ibuf, pw._abuf, pw._aibuf)
    fast = am.out.copy()
    added_mass_forces_path(pw._fbuf, pw._ibuf, am.ebuf, am.eibuf, AM_GENERAL)
    gen = pw._gen[am.dof0:am.dof0 + n]
    assert np.abs(am.out - gen).max() > 1.0                     # the correction is not negligible
    assert np.array_equal(fast[6:], gen[6:])                    # it acts on the root's dofs only
    assert np.allclose(fast, am.out, rtol=0, atol=TOL_DART_REL * np.abs(am.out).max())
    return fast


@pytest.mark.parametrize("prismatic", [None, "Shoulder"])
def test_root_only_added_mass_fast_path_is_the_general_solve(prismatic):
    """With added mass on the free root alone (the g500), the step uses the root's articulated
    inertia (physics_kernels._root_added_mass_forces); it equals the general M + J^T M_A J
    solve, which the test above holds to DART, with joint damping on every dof (the implicit
    dt D terms), a revolute or a prismatic joint in the arm."""
    from uwscene.physics_kernels import AM_ROOT, added_mass_views
    pw, skel, spec = arm_world(prismatic=prismatic)
    (am,) = pw._am
    n, nbe = skel.getNumDofs(), skel.getNumBodyNodes()
    av = added_mass_views(am.ebuf, n, 1, nbe)
    av.damping[:] = np.random.default_rng(3).uniform(0.5, 20.0, n)     # both paths read it
    paths_agree(pw, am, n, AM_ROOT)


@pytest.mark.parametrize("depth", [20.0, 0.05])
def test_rigid_added_mass_fast_path_is_the_general_solve(depth):
    """The black box (two bodies, welded): its constant inertia at the CoB (AM_RIGID) gives the
    general solve's forces, deep (the precomputed inverse) and at the surface (M_A scaled by
    the fall-off: a solve), in a current, tumbling, under a held wrench."""
    from uwscene.physics_kernels import AM_RIGID, AM_ROOT, added_mass_forces_path, added_mass_views
    spec = load_robot(ROBOTS / "blackbox" / "blackbox.xacro", Resolver(ROBOTS), Diagnostics())
    scene = Scene(path=Path("/nonexistent/test.xml"), ocean=OceanState(ocean_surface_height=0.0),
                  sim=SimParams(), vehicles=(Vehicle(spec.name, "blackbox.xacro", position=(0, 0, -depth)),))
    pw = PhysicsWorld(scene, {spec.name: spec}, diag=Diagnostics())
    skel = pw.world.getSkeleton(spec.name)
    assert skel.getNumBodyNodes() > 1                            # the handle is a welded body
    rng = np.random.default_rng(11)
    q = skel.getPositions()
    q[:3] = rng.normal(size=3) * 0.7
    skel.setPositions(q)
    skel.setVelocities(rng.normal(size=6) * 0.8)
    pw.set_current((0.2, -0.1, 0.05))
    pw.apply_control(spec.name, np.array([3.0, -2, 5, 0.5, -1, 2]), np.zeros(0))
    pw.restore(pw.snapshot())
    (am,) = pw._am
    kf = added_mass_views(am.ebuf, 6, 1, skel.getNumBodyNodes()).kf[0]      # the surface factor
    assert (kf == 1.0) == (depth > 1.0)
    fast = paths_agree(pw, am, 6, AM_RIGID)
    added_mass_forces_path(pw._fbuf, pw._ibuf, am.ebuf, am.eibuf, AM_ROOT)
    assert np.allclose(am.out, fast, rtol=0, atol=TOL_DART_REL * np.abs(fast).max())



def test_project_robots_carry_the_statics_estimates():
    """robots/g500 and robots/blackbox: their <added_mass> is robots/statics.py's spheroid and
    flat-plate estimate, as rounded in the xacros (3 significant figures)."""
    import importlib.util
    sp = importlib.util.spec_from_file_location("uwscene_robot_statics_am", ROBOTS / "statics.py")
    st = importlib.util.module_from_spec(sp)
    sp.loader.exec_module(st)
    r = st.compute()
    for est, urdf in (("g500_added_mass", "g500_added_mass_urdf"), ("box_added_mass", "box_added_mass_urdf")):
        assert np.allclose(r[urdf], r[est], rtol=5e-3, atol=0), (est, r[est], r[urdf])
    # Lamb's coefficients of a 4.18 : 1 spheroid (Fossen's tables: k1 0.077, k2 0.867 near a/b 4.2)
    a, b = r["g500_spheroid_ab"]
    m_f = 1000.0 * 4 / 3 * np.pi * a * b * b
    assert m_f == pytest.approx(100 * 1.01, rel=TOL_EXACT)     # the vehicle's displaced water
    assert r["g500_added_mass"][0] / m_f == pytest.approx(0.0765, abs=5e-4)
    assert r["g500_added_mass"][1] / m_f == pytest.approx(0.8673, abs=5e-4)
