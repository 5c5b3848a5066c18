"""The non-ray sensors (uwscene/sensors.py) against analytic values, in short runs of scenes built
here (noise off unless said): pressure vs depth under both models, the DVL as the sensor point's
velocity (omega x r) in its frame and water track relative to the current, the IMU's orientation,
specific force at rest and yaw rate, GPS only at the surface (and the geodetic fix), ForceSensor
against a resting box's weight, noise statistics over 10k model samples, and every MCAP message
decoded by mcap_ros2 and by rosbags against the CSV."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uwscene.errors import SceneError
from uwscene.frames import matrix_rpy, quaternion_matrix, rpy_rotation
from uwscene.record import read_log
from uwscene.robot import Geometry, Hydro, LinkSpec, RobotSpec
from uwscene.scenario import Scenario, parse_scenario
from uwscene.scene import (DvlSensor, ForceSensor, GpsSensor, Imu, ObjectPhysics, OceanState, PressureSensor,
                           RawElement, Scene, SceneObject, SensorTopicInterface, SimParams, Vehicle)
from uwscene.sensors import (GPS_GATE_M, P_ATM_PA, RHO_SEAWATER, DvlDatasheet, Pressure, SensorOptions,
                             SensorSchedule, StateView, build_sensors)
from uwscene.simulation import Simulation

from test_physics_dart import box_inertial, seabed_mesh

G = 9.81
RATE = 10                  # Hz: every sensor and the log (samples fall on log rows)
TOL_EXACT = 1e-9           # values the model computes in closed form from the engine's state
TOL_MOTION = 1e-6          # against the analytic motion (torque-free spin, constant drift): m/s, rad
TOL_REST_ACC = 1e-6        # m/s^2, specific force of a neutral body at rest
TOL_FORCE_REL = 0.01       # contact wrench of a box come to rest, relative to its weight
TOL_NOISE_REL = 0.05       # sample std over N_NOISE samples vs std (the 5 %)
N_NOISE = 10_000
TOL_GEODETIC_M = 1e-3       # the fix's ENU offset (about 100 m) back through ECEF: flat-earth error

SPIN_W = 0.5                      # rad/s about z
SPIN_V = (0.3, -0.1, 0.0)         # m/s, world
CURRENT = (0.1, -0.2, 0.05)       # m/s, world
DVL_MOUNT = ((0.5, 0.2, -0.3), (0.0, 0.0, 0.4))
IMU_MOUNT = ((0.0, 0.0, 0.0), (0.05, 0.1, -0.2))
PRESSURE_MOUNT = ((0.3, 0.0, 0.2), (0.0, 0.0, 0.0))
GPS_MOUNT = ((-0.4, 0.0, 0.2), (0.0, 0.0, 0.0))


# ----------------------------------------------------------------------------- scenes
def neutral_box(name: str, inertial_xyz=(0.0, 0.0, 0.0), hydro=True) -> RobotSpec:
    """A 100 kg box, symmetric about z (a spin about z is steady), neutrally buoyant, no drag."""
    size = (0.4, 0.4, 0.2)
    lk = LinkSpec("base_link", inertial=box_inertial(100.0, size, inertial_xyz),
                  collisions=(Geometry("box", size=size),),
                  hydro=Hydro(compensation=1.0, cob=inertial_xyz) if hydro else None)
    return RobotSpec(name=name, links=(lk,), joints=(), root="base_link", base_link="base_link")


def probe(name, position, orientation=(0.0, 0.0, 0.0), std=0.0) -> Vehicle:
    def s(cls, kind, mount):
        return (cls(f"{name}_{kind}", "base_link", position=mount[0], orientation=mount[1], std=std),)
    return Vehicle(name, f"{name}.urdf", position=position, orientation=orientation,
                   imus=s(Imu, "imu", IMU_MOUNT), pressure_sensors=s(PressureSensor, "pressure", PRESSURE_MOUNT),
                   gps_sensors=s(GpsSensor, "gps", GPS_MOUNT), dvl_sensors=s(DvlSensor, "dvl", DVL_MOUNT))


VEHICLES = {"still": ((0.0, 0.0, -5.0), (0.0, 0.0, 0.0)),
            "tilted": ((3.0, 0.0, -5.0), (0.1, -0.2, 0.3)),
            "spinner": ((6.0, 0.0, -5.0), (0.0, 0.0, 0.0)),
            "floater": ((100.0, 50.0, -0.3), (0.0, 0.0, 0.0))}     # GPS antenna at z = -0.1


def interfaces(vehicles) -> tuple:
    kinds = {"imu": "ImuToROSImu", "pressure": "PressureSensorToROS", "gps": "GPSSensorToROS",
             "dvl": "DVLSensorToROS"}
    return tuple(SensorTopicInterface(k, f"{v}_{s}", f"/{v}/{s}", RATE) for v in vehicles for s, k in kinds.items())


def probe_scene(tmp_path: Path) -> tuple[Scene, dict]:
    vehicles = tuple(probe(n, p, o) for n, (p, o) in VEHICLES.items())
    raw = (RawElement("nedOrigin", "<nedOrigin><lat>45</lat><lon>0</lon></nedOrigin>"),)
    scene = Scene(path=tmp_path / "probe.xml", ocean=OceanState(ocean_surface_height=0.0), sim=SimParams(),
                  vehicles=vehicles, ros_interfaces=interfaces(VEHICLES), raw=raw)
    return scene, {n: neutral_box(n) for n in VEHICLES}


def run_sim(tmp_path, scene, robots, model, duration=1.0, current=(0.0, 0.0, 0.0), setup=None, out="out"):
    from uwscene.scenario import CurrentSpec
    sc = Scenario(path=scene.path, scene=scene.path, duration=duration, log_rate=RATE, seed=7,
                  current=CurrentSpec(current), sensors=SensorOptions(model=model, noise=False))
    sim = Simulation(sc, scene, robots, outdir=tmp_path / out, plots=False)
    if setup is not None:
        setup(sim)
    samples = []
    while not sim.done:
        sim.step()
        if abs(sim.time * RATE - round(sim.time * RATE)) < 1e-9:   # a sensor tick
            samples.append((sim.time, {k: sim.sensor(*k) for k in (x.key for x in sim.sensors)}))
    sim.close()
    return sim, samples


def spin(sim):
    """The spinner gets w = SPIN_W about z and v = SPIN_V (FreeJoint velocities [w; v], world)."""
    snap = list(sim.world.snapshot())
    states = list(snap[2])
    i = sim.world.entities.index("spinner")
    q, dq = states[i]
    states[i] = (q, np.r_[0.0, 0.0, SPIN_W, SPIN_V])
    snap[2] = states
    sim.world.restore(tuple(snap))


@pytest.fixture(scope="module")
def probe_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("probe")
    scene, robots = probe_scene(tmp)
    return {m: (scene, *run_sim(tmp, scene, robots, m, current=CURRENT, setup=spin, out=m))
            for m in ("uwsim", "realistic")}


# ----------------------------------------------------------------------------- the models
def _mount(m):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rpy_rotation(m[1]), m[0]
    return T


def spinner_pose(t):
    """Analytic pose (4,4) of the spinner's link at t: yaw SPIN_W t, drift SPIN_V t."""
    T = np.eye(4)
    T[:3, :3] = rpy_rotation((0.0, 0.0, SPIN_W * t))
    T[:3, 3] = np.array(VEHICLES["spinner"][0]) + np.array(SPIN_V) * t
    return T


@pytest.mark.parametrize("model", ["uwsim", "realistic"])
def test_pressure_is_the_sensors_depth(probe_runs, model):
    scene, sim, samples = probe_runs[model]
    for name in ("still", "tilted"):
        (p, rpy) = VEHICLES[name]
        z = (np.array(p) + rpy_rotation(rpy, "vehicle") @ np.array(PRESSURE_MOUNT[0]))[2]
        for t, s in samples:
            value = s[(name, f"{name}_pressure")].pressure
            if model == "uwsim":     # UWSim: the localized-world z in metres, negative in a z-up scene
                assert value == pytest.approx(z, abs=TOL_MOTION)
            else:                    # absolute Pa: atmosphere + rho g depth
                assert value == pytest.approx(P_ATM_PA + RHO_SEAWATER * G * (-z), abs=RHO_SEAWATER * G * TOL_MOTION)


@pytest.mark.parametrize("model", ["uwsim", "realistic"])
def test_dvl_is_the_sensor_points_velocity_in_its_frame(probe_runs, model):
    scene, sim, samples = probe_runs[model]
    r, M = np.array(DVL_MOUNT[0]), _mount(DVL_MOUNT)
    w = np.array([0.0, 0.0, SPIN_W])
    assert len(samples) == RATE       # t = 0.1 ... 1.0 (row 0's tick is before the first step)
    for t, s in samples:
        T = spinner_pose(t)
        R = (T @ M)[:3, :3]
        v_point = np.array(SPIN_V) + np.cross(w, T[:3, :3] @ r)
        d = s[("spinner", "spinner_dvl")]
        np.testing.assert_allclose((d.vx, d.vy, d.vz), R.T @ v_point, atol=TOL_MOTION)
        if model == "realistic":    # water track: relative to the current
            np.testing.assert_allclose((d.ux, d.uy, d.uz), R.T @ (v_point - np.array(CURRENT)), atol=TOL_MOTION)
            assert d.valid == 1.0   # no cast in this run: bottom lock assumed
        # at rest the DVL reads 0 (UWSim's first-sample spike is gone)
        rest = s[("still", "still_dvl")]
        assert max(abs(rest.vx), abs(rest.vy), abs(rest.vz)) < TOL_MOTION


@pytest.mark.parametrize("model", ["uwsim", "realistic"])
def test_imu_orientation_is_the_links(probe_runs, model):
    scene, sim, samples = probe_runs[model]
    p, rpy = VEHICLES["tilted"]
    R_expect = rpy_rotation(rpy, "vehicle") @ rpy_rotation(IMU_MOUNT[1])   # UWSim's vehicle order
    for t, s in samples:
        i = s[("tilted", "tilted_imu")]
        assert math.isclose(i.qx ** 2 + i.qy ** 2 + i.qz ** 2 + i.qw ** 2, 1.0, abs_tol=TOL_EXACT)
        np.testing.assert_allclose(quaternion_matrix((i.qx, i.qy, i.qz, i.qw)), R_expect, atol=TOL_MOTION)
        sp = s[("spinner", "spinner_imu")]
        R_spin = spinner_pose(t)[:3, :3] @ rpy_rotation(IMU_MOUNT[1])
        np.testing.assert_allclose(quaternion_matrix((sp.qx, sp.qy, sp.qz, sp.qw)), R_spin, atol=TOL_MOTION)


def test_realistic_imu_specific_force_and_yaw_rate(probe_runs):
    scene, sim, samples = probe_runs["realistic"]
    Rm = rpy_rotation(IMU_MOUNT[1])
    for t, s in samples:
        for name in ("still", "spinner"):   # the IMU sits at the centre of mass: a = 0 for both
            R = rpy_rotation(VEHICLES[name][1], "vehicle") if name == "still" else spinner_pose(t)[:3, :3]
            i = s[(name, f"{name}_imu")]
            np.testing.assert_allclose((i.ax, i.ay, i.az), (R @ Rm).T @ np.array([0.0, 0.0, G]), atol=TOL_REST_ACC)
        i = s[("spinner", "spinner_imu")]
        np.testing.assert_allclose((i.wx, i.wy, i.wz), Rm.T @ np.array([0.0, 0.0, SPIN_W]), atol=TOL_MOTION)
        i = s[("still", "still_imu")]
        np.testing.assert_allclose((i.wx, i.wy, i.wz), 0.0, atol=TOL_MOTION)
    # at rest with the IMU upright: +g along its z (up)
    up = sample_imu_upright()
    assert up == pytest.approx((0.0, 0.0, G), abs=TOL_REST_ACC)


def sample_imu_upright():
    """A realistic IMU at rest, upright, from a StateView a physics step apart (the model alone)."""
    imu = build_sensors(Scene(vehicles=(Vehicle("v", "v.urdf", imus=(Imu("i", "base"),)),)),
                        SensorOptions("realistic", noise=False))[0]
    prev = _view(0.0)
    s = imu.sample(_view(0.001, previous=prev), 0.001)
    return (s.ax, s.ay, s.az)


def enu_of(lat, lon, lat0, lon0):
    """(east, north) m of a WGS84 fix relative to an origin, through ECEF (the standard closed forms)."""
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)

    def ecef(la, lo):
        la, lo = math.radians(la), math.radians(lo)
        n = a / math.sqrt(1 - e2 * math.sin(la) ** 2)
        return np.array([n * math.cos(la) * math.cos(lo), n * math.cos(la) * math.sin(lo), n * (1 - e2) * math.sin(la)])
    d = ecef(lat, lon) - ecef(lat0, lon0)
    la, lo = math.radians(lat0), math.radians(lon0)
    east = np.array([-math.sin(lo), math.cos(lo), 0.0])
    north = np.array([-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)])
    return float(east @ d), float(north @ d)


@pytest.mark.parametrize("model", ["uwsim", "realistic"])
def test_gps_only_at_the_surface(probe_runs, model):
    scene, sim, samples = probe_runs[model]
    for t, s in samples:
        for name in ("still", "tilted", "spinner"):
            g = s[(name, f"{name}_gps")]
            assert all(math.isnan(v) for v in g.values())
        g = s[("floater", "floater_gps")]
        x, y = np.array(VEHICLES["floater"][0][:2]) + np.array(GPS_MOUNT[0][:2])
        if model == "uwsim":     # x and y in the latitude and longitude fields (metres)
            assert (g.x, g.y) == pytest.approx((x, y), abs=TOL_MOTION)
        else:                    # geodetic from nedOrigin (45 N, 0 E), world = ENU: back through ECEF
            east, north = enu_of(g.latitude, g.longitude, 45.0, 0.0)
            assert (east, north) == pytest.approx((x, y), abs=TOL_GEODETIC_M)
    log = read_log(sim.outdir / "log.csv")
    assert np.isnan(log["still.sensor.still_gps.x" if model == "uwsim" else "still.sensor.still_gps.latitude"]).all()
    # the gate is UWSim's: within 0.5 m of the surface
    assert GPS_GATE_M == 0.5


# ----------------------------------------------------------------------------- ForceSensor
BOX_M = 10.0
COG = (0.05, 0.0, 0.0)
FORCE_OFFSETR = (0.0, 0.0, math.pi / 2)


@pytest.fixture(scope="module")
def resting_box(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("force")
    ground = SceneObject("ground", "flat.ply", path=seabed_mesh(tmp / "flat.ply", amp=0.0),
                         physics=ObjectPhysics(mass=0.0, collision_shape_type="trimesh"))
    size = (0.4, 0.4, 0.2)
    lk = LinkSpec("base_link", inertial=box_inertial(BOX_M, size, COG), collisions=(Geometry("box", size=size),))
    robots = {"box": RobotSpec(name="box", links=(lk,), joints=(), root="base_link", base_link="base_link"),
              "probe": neutral_box("probe")}
    veh = Vehicle("box", "box.urdf", position=(0.0, 0.0, 0.1005), orientation=(0.0, 0.0, 0.5),
                  force_sensors=(ForceSensor("wrench", "base_link", offsetr=FORCE_OFFSETR),))
    far = Vehicle("probe", "probe.urdf", position=(0.0, 3.0, -15.0))     # under water, touching nothing
    ifaces = (SensorTopicInterface("contactSensorToROS", "box", "/box/contact", RATE),
              SensorTopicInterface("contactSensorToROS", "probe", "/probe/contact", RATE),
              SensorTopicInterface("ForceSensorROS", "wrench", "/box/wrench", RATE))
    scene = Scene(path=tmp / "force.xml", ocean=OceanState(ocean_surface_height=-10.0), sim=SimParams(),
                  vehicles=(veh, far), objects=(ground,), ros_interfaces=ifaces)
    return run_sim(tmp, scene, robots, "uwsim", duration=1.5)


def test_force_sensor_reads_the_resting_boxs_weight(resting_box):
    sim, samples = resting_box
    t, s = samples[-1]
    f = s[("box", "wrench")]
    W = BOX_M * G
    # contact wrench on the link at rest = -(gravity's): up by W, torque -(r_cog x m g) about the origin;
    # in the link frame (yaw only) then turned by offsetr
    torque_link = -np.cross(COG, (0.0, 0.0, -W))
    Rs = rpy_rotation(FORCE_OFFSETR)
    np.testing.assert_allclose((f.fx, f.fy, f.fz), Rs.T @ np.array([0.0, 0.0, W]), atol=TOL_FORCE_REL * W)
    np.testing.assert_allclose((f.tx, f.ty, f.tz), Rs.T @ torque_link, atol=TOL_FORCE_REL * W * COG[0])
    assert s[("box", "contact")].contact == 1.0 and s[("probe", "contact")].contact == 0.0


# ----------------------------------------------------------------------------- records
def _field(msg, path):
    for part in path.split("."):
        msg = getattr(msg, part)
    return msg


MSG_FIELDS = {   # CSV field -> message attribute path
    "imu": {"qx": "orientation.x", "qy": "orientation.y", "qz": "orientation.z", "qw": "orientation.w",
            "wx": "angular_velocity.x", "wy": "angular_velocity.y", "wz": "angular_velocity.z",
            "ax": "linear_acceleration.x", "ay": "linear_acceleration.y", "az": "linear_acceleration.z"},
    "pressure": {"pressure": "pressure"},
    "gps": {"x": "latitude", "y": "longitude", "latitude": "latitude", "longitude": "longitude"},
    "dvl": {"vx": "bi_x_axis", "vy": "bi_y_axis", "vz": "bi_z_axis", "ux": "wi_x_axis", "uy": "wi_y_axis",
            "uz": "wi_z_axis"},
    "force": {"fx": "wrench.force.x", "fy": "wrench.force.y", "fz": "wrench.force.z", "tx": "wrench.torque.x",
              "ty": "wrench.torque.y", "tz": "wrench.torque.z"},
    "contact": {"contact": "data"},
}
TYPES = {("imu", "uwsim"): "sensor_msgs/msg/Imu", ("imu", "realistic"): "sensor_msgs/msg/Imu",
         ("pressure", "uwsim"): "underwater_sensor_msgs/msg/Pressure",
         ("pressure", "realistic"): "sensor_msgs/msg/FluidPressure",
         ("gps", "uwsim"): "sensor_msgs/msg/NavSatFix", ("gps", "realistic"): "sensor_msgs/msg/NavSatFix",
         ("dvl", "uwsim"): "underwater_sensor_msgs/msg/DVL", ("dvl", "realistic"): "underwater_sensor_msgs/msg/DVL",
         ("force", "uwsim"): "geometry_msgs/msg/WrenchStamped", ("contact", "uwsim"): "std_msgs/msg/Bool"}


def _decoded(path: Path):
    """{(topic, ns): (schema name, mcap_ros2 message, rosbags message)} for the sensor topics."""
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    a = {(m.channel.topic, m.log_time_ns): (m.schema.name, m.ros_msg) for m in read_ros2_messages(str(path))}
    out = {}
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as r:
        for con, ns, raw in r.messages():
            if con.msgtype in {v for v in TYPES.values()}:
                out[(con.topic, ns)] = (*a[(con.topic, ns)], r.deserialize(raw, con.msgtype))
    return out


def _check_records(sim):
    log = read_log(sim.outdir / "log.csv")
    msgs = _decoded(sim.outdir / "log.mcap")
    rows = {round(t * RATE): i for i, t in enumerate(log["t"])}
    seen = set()
    for x in sim.sensors:
        if x.kind == "pressure" and x.model == "realistic":
            fields = {"pressure": "fluid_pressure"}
        else:
            fields = {f: MSG_FIELDS[x.kind][f] for f in x.fields if f in MSG_FIELDS[x.kind]}
        n = 0
        for (topic, ns), (schema, m1, m2) in msgs.items():
            if topic != x.topic:
                continue
            n += 1
            assert schema == TYPES[(x.kind, x.model)]
            for m in (m1, m2) if x.msg_type != "std_msgs/Bool" else ():   # UWSim's Bool has no header
                assert m.header.frame_id == x.frame_id
                assert m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec == ns
            i = rows[round(ns * 1e-9 * RATE)]
            for f, attr in fields.items():
                csv = log[f"{x.vehicle}.sensor.{x.name}.{f}"][i]
                for m in (m1, m2):
                    v = float(_field(m, attr))
                    # underwater_sensor_msgs/Pressure is float32
                    tol = abs(csv) * 2 ** -23 if schema.endswith("/Pressure") else 0.0
                    assert abs(v - csv) <= tol, (topic, f, v, csv)
            if x.kind == "dvl" and x.model == "realistic":
                assert (m1.bi_status == "A") == (log[f"{x.vehicle}.sensor.{x.name}.valid"][i] == 1.0)
        expect = 0 if x.kind == "gps" and x.vehicle != "floater" else round(sim.time * RATE) + 1
        assert n == expect, (x.topic, n)       # GPS too deep: nothing published
        seen.add(x.topic)
    return seen


@pytest.mark.parametrize("model", ["uwsim", "realistic"])
def test_every_message_decodes_and_matches_the_csv(probe_runs, model):
    scene, sim, samples = probe_runs[model]
    assert _check_records(sim) == {ri.topic for ri in scene.ros_interfaces}
    # each sensor frame is in /tf_static, hanging from its link with its mount
    from mcap_ros2.reader import read_ros2_messages
    (tf,) = [m.ros_msg for m in read_ros2_messages(str(sim.outdir / "log.mcap"), topics=["/tf_static"])]
    edges = {t.child_frame_id: t for t in tf.transforms}
    for x in sim.sensors:
        e = edges[x.frame_id]
        assert e.header.frame_id == f"{x.vehicle}/{x.link}"
        tr = e.transform.translation
        np.testing.assert_allclose((tr.x, tr.y, tr.z), x.mount[:3, 3], atol=1e-12)
        q = e.transform.rotation
        np.testing.assert_allclose(quaternion_matrix((q.x, q.y, q.z, q.w)), x.mount[:3, :3], atol=1e-12)


def test_force_and_contact_messages_match_the_csv(resting_box):
    sim, _ = resting_box
    assert _check_records(sim) == {"/box/contact", "/probe/contact", "/box/wrench"}


def test_csv_sensor_columns_nan_before_the_first_sample(tmp_path):
    """A 2 Hz sensor logged at 10 Hz: NaN never appears after its first tick (row 0), and the latest
    sample holds between ticks."""
    scene, robots = probe_scene(tmp_path)
    v = scene.vehicles[0]
    scene = Scene(path=scene.path, vehicles=(v,), ros_interfaces=(
        SensorTopicInterface("PressureSensorToROS", "still_pressure", "/p", 2),))
    sc = Scenario(path=scene.path, scene=scene.path, duration=1.0, log_rate=RATE,
                  sensors=SensorOptions(noise=False))
    with Simulation(sc, scene, {"still": robots["still"]}, outdir=tmp_path / "o", plots=False) as sim:
        sim.run()
    log = read_log(tmp_path / "o" / "log.csv")
    cols = [c for c in log if ".sensor." in c]
    assert cols == [f"still.sensor.still_{k}.{f}" for k, fs in (("imu", "qx qy qz qw"), ("pressure", "pressure"),
                                                                 ("gps", "x y"), ("dvl", "vx vy vz"))
                    for f in fs.split()]
    assert not np.isnan(log["still.sensor.still_pressure.pressure"]).any()
    assert sim.sensor("still", "still_pressure").stamp == 1.0      # ticks at 0, 0.5, 1.0
    with pytest.raises(KeyError, match="sensors: still/still_imu"):
        sim.sensor("still", "nope")


# ----------------------------------------------------------------------------- noise, seeds
def _view(t=0.0, z=-5.0, previous=None):
    T = np.eye(4)
    T[2, 3] = z
    return StateView(t=t, poses={"v": {"base": T}}, twists={"v": {"base": (np.zeros(3), np.zeros(3))}},
                     scene_from_world=np.eye(4), gravity=np.array([0.0, 0.0, -G]), current=np.zeros(3),
                     surface_z=0.0, dt=0.001, previous=previous)


def _noise_scene(std, name="s"):
    kw = dict(position=(0.0, 0.0, 0.0), std=std)
    return Scene(vehicles=(Vehicle("v", "v.urdf", imus=(Imu(name, "base", **kw),),
                                   pressure_sensors=(PressureSensor(name, "base", **kw),),
                                   gps_sensors=(GpsSensor(name, "base", **kw),),
                                   dvl_sensors=(DvlSensor(name, "base", **kw),)),))


def _draw(sensor, n=N_NOISE, z=-5.0):
    return np.array([sensor.values(sensor.sample(_view(k * 0.1, z), k * 0.1)) for k in range(n)])


@pytest.mark.parametrize("model", ["uwsim", "realistic"])
def test_noise_std_over_10k_samples(model):
    std = 0.02
    imu, pressure, gps, dvl = build_sensors(_noise_scene(std), SensorOptions(model), seed=11)
    assert np.std(_draw(pressure)[:, 0]) == pytest.approx(std, rel=TOL_NOISE_REL)
    d = _draw(dvl)
    for k in range(3):
        assert np.std(d[:, k]) == pytest.approx(std, rel=TOL_NOISE_REL)
    g = _draw(gps, z=0.0)
    if model == "uwsim":
        assert np.std(g[:, 0]) == pytest.approx(std, rel=TOL_NOISE_REL)
    else:   # metres of northing turned into degrees of latitude
        assert np.std(g[:, 0]) * DEG_LAT_0_M() == pytest.approx(std, rel=TOL_NOISE_REL)
    q = _draw(imu)
    # UWSim's orientation noise: N = Rz(n3) Ry(n2) Rx(n1) on the world side of R (identity here)
    angles = np.array([matrix_rpy(quaternion_matrix(row[:4])) for row in q])
    for k in range(3):
        assert np.std(angles[:, k]) == pytest.approx(std, rel=TOL_NOISE_REL)


def DEG_LAT_0_M():
    """WGS84 meridian degree at the equator (m): a (1 - e^2) pi / 180."""
    f = 1 / 298.257223563
    return 6378137.0 * (1 - f * (2 - f)) * math.pi / 180


def test_realistic_defaults_come_from_the_datasheets():
    """No scene std: the datasheet class's white noise (pressure 60 Pa); noise='off' zeroes it."""
    p = build_sensors(_noise_scene(0.0), SensorOptions("realistic"), seed=1)[1]
    assert isinstance(p, Pressure) and p.msg_type == "sensor_msgs/FluidPressure"
    assert np.std(_draw(p)[:, 0]) == pytest.approx(60.0, rel=TOL_NOISE_REL)
    quiet = build_sensors(_noise_scene(0.5), SensorOptions("realistic", noise=False), seed=1)[1]
    assert np.std(_draw(quiet, n=100)[:, 0]) == 0.0
    # bottom lock is lost beyond the DVL's range
    dvl = build_sensors(_noise_scene(0.0), SensorOptions("realistic", noise=False))[3]
    view = _view()
    for h, valid in ((DvlDatasheet().max_range - 1.0, 1.0), (DvlDatasheet().max_range + 1.0, 0.0)):
        view.cast = lambda o, d, r, h=h, **kw: np.array([h if h <= r else math.inf])
        s = dvl.sample(view, 0.0)
        assert s.valid == valid and math.isnan(s.vx) == (valid == 0.0) and s.ux == 0.0


def test_noise_is_seeded_per_sensor_and_reproducible():
    def seq(seed, name):
        return _draw(build_sensors(_noise_scene(0.1, name), SensorOptions(), seed=seed)[1], n=50)[:, 0]
    a = seq(3, "s")
    np.testing.assert_array_equal(a, seq(3, "s"))
    assert not np.array_equal(a, seq(4, "s"))          # another scenario seed
    assert not np.array_equal(a, seq(3, "t"))          # another sensor: its own generator


def test_schedule_due_steps():
    class S:
        needs_previous = False

        def __init__(self, rate):
            self.rate = rate
    a, b = S(20.0), S(3.0)
    sched = SensorSchedule([a, b], 1000.0)
    ticks = {id(a): [], id(b): []}
    s = 0
    while s <= 1000:
        for x in sched.due(s):
            ticks[id(x)].append(s)
        s = sched.next_stop(s)
    assert ticks[id(a)] == list(range(0, 1001, 50))
    assert ticks[id(b)] == [0, 334, 667, 1000]          # first step with step / 1000 >= k / 3


def test_scenario_sensors_element(tmp_path):
    f = tmp_path / "s.xml"
    f.write_text('<scenario scene="x.xml">\n  <sensors model="realistic" noise="off"/>\n</scenario>\n')
    assert parse_scenario(f).sensors == SensorOptions("realistic", noise=False)
    f.write_text('<scenario scene="x.xml"/>')
    assert parse_scenario(f).sensors == SensorOptions()
    f.write_text('<scenario scene="x.xml">\n  <sensors model="exact"/>\n</scenario>\n')
    with pytest.raises(SceneError, match=r"model='exact' is not valid \(valid: uwsim, realistic\)") as e:
        parse_scenario(f)
    assert e.value.line == 2


@pytest.mark.parametrize("model", ["uwsim", "realistic"])
def test_plot_series_depth_and_dvl_against_truth(probe_runs, model, tmp_path):
    """plots/: depth from the pressure sensor against the true depth, DVL against the true
    velocity of its point, from the CSV alone (both models)."""
    from uwscene.plots import sensor_series, write_sensor_plots
    scene, sim, _ = probe_runs[model]
    log = read_log(sim.outdir / "log.csv")
    W = sim.world.world_from_scene
    chosen = [x for x in sim.sensors if x.vehicle in ("tilted", "spinner") and x.kind in ("pressure", "dvl")]
    for x in chosen:
        measured, true = sensor_series(log, x, W, 0.0, G)
        np.testing.assert_allclose(measured, true, atol=TOL_MOTION)
    pressure = next(x for x in chosen if x.kind == "pressure")
    assert sensor_series(log, pressure, W, 0.0, G)[1] == pytest.approx(
        -(VEHICLES[pressure.vehicle][0][2] + (rpy_rotation(VEHICLES[pressure.vehicle][1], "vehicle")
                                             @ np.array(PRESSURE_MOUNT[0]))[2]), abs=TOL_MOTION)
    files = write_sensor_plots(sim.outdir / "log.csv", tmp_path, chosen, sim.layouts, W, 0.0, G)
    assert sorted(f.name for f in files) == sorted(f"{x.vehicle}_{x.name}_{'depth' if x.kind == 'pressure' else 'velocity'}.png"
                                                   for x in chosen)


def test_sensor_on_an_unknown_link_is_dropped_with_a_warning():
    from uwscene.errors import Diagnostics
    diag = Diagnostics()
    scene = Scene(path=Path("s.xml"), vehicles=(Vehicle("v", "v.urdf", imus=(Imu("ok", "base"), Imu("lost", "arm"))),
                                                ))
    built = build_sensors(scene, links={"v": ("base",)}, diag=diag)
    assert [x.name for x in built] == ["ok"]
    assert len(diag.warnings) == 1 and "no link 'arm' (links: base): dropped" in diag.warnings[0]


def test_samples_are_frozen_and_pickle():
    import dataclasses
    import pickle
    p = build_sensors(_noise_scene(0.0), SensorOptions())[1]
    s = p.sample(_view(), 0.0)
    assert pickle.loads(pickle.dumps(s)) == s and s.pressure == -5.0 and s.stamp == 0.0 and s.frame_id == "v/s"
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.pressure = 1.0
