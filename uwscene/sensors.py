"""UWSim's vehicle sensors as models: IMU, pressure, GPS, DVL, ForceSensor and contact (docs/sensors.md).

The interface (the ray-cast sensors of uwscene/raycast.py implement it too)
-----------------------------------------------------------------------------
A `Sensor` is one model object per scene sensor, built by `build_sensors(scene, options, seed)`:

  vehicle, name      the scene names; `key` = (vehicle, name) is what `sim.sensor()` takes
  kind               'imu' | 'pressure' | 'gps' | 'dvl' | 'force' | 'contact' (| 'range' ...)
  rate               Hz: its rosInterface's rate, else UWSim's default 10 Hz
  link, mount        the link it hangs from and the (4,4) link -> sensor transform (UWSim's
                     convention: p_link = R(r, p, y) p_s + t, R = Rz(y) Ry(p) Rx(r))
  frame_id           'vehicle/name', the frame of every message header and of its /tf_static edge
  fields             CSV fields: log.csv gets one `vehicle.sensor.name.FIELD` column per field
  topic, msg_type    the rosInterface's topic (None without one: CSV only) and the ROS 2 type
  needs_previous     True when `sample` reads `view.previous` (the state one physics step before:
                     the realistic IMU's acceleration); the scheduler then stops there too
  sample(view, t)    -> a frozen `SensorSample` (stamp + fields as attributes), from that step's
                     state; `values(s)` is its CSV row part, `ros_message(s)` its message fields
                     (a dict; None: nothing published this tick, e.g. GPS too deep)

`StateView` is what the simulation hands `sample`: world-frame link poses and twists of the step,
the scene frame, gravity, the surface, the current, the contact wrenches and `cast`, a ray-cast
function `cast(origins (n,3), directions (n,3), max_range, near=0, exclude=None) -> (n,) distances
(inf: no hit; `exclude`: an entity the rays pass through) the simulation provides from
uwscene/raycast.py when the scene has a ray sensor (None otherwise). Sensors never import DART or GL.
`SensorSchedule` turns rates into due physics steps (the integer event clock of simulation.py).

Plugging a sensor in: a kind in `INTERFACE_KIND` (its rosInterface tag) and `_CLASSES`, a
`FIELDS[(kind, model)]` entry, and a loop in `build_sensors` over the vehicle's elements; the
simulation (`Simulation._init_sensors`) schedules every built sensor, logs its fields, publishes
`ros_message` through `McapLog.write_sensor` (any type whose msgdef is in mcap_ros2._MSG encodes
generically) and hands `StateView.cast` from `Simulation._sensor_cast`.

Two models (`SensorOptions.model`, the scenario's `<sensors model=.../>`): `uwsim` reproduces
UWSim's values (docs/sensors.md, section 4), `realistic` measures what the real instruments do, with
defaults from the datasheet classes below. Each sensor has its own numpy generator seeded from
(scenario seed, vehicle, sensor name) (UWSim shares one static generator per class).
"""
from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field, make_dataclass
from typing import Callable

import numpy as np

from uwscene.frames import homogeneous, matrix_quaternion, rpy_rotation

MODELS = ("uwsim", "realistic")
DEFAULT_RATE_HZ = 10.0              # UWSim's rosInterface default (ConfigXMLParser.cpp:1456)
GPS_GATE_M = 0.5                    # UWSim publishes a fix only within 0.5 m of the surface
P_ATM_PA = 101325.0                 # standard atmosphere
RHO_SEAWATER = 1025.0               # kg/m^3
WGS84_A, WGS84_F = 6378137.0, 1.0 / 298.257223563


# --------------------------------------------------------------------------------------------
# Options and datasheet classes
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SensorOptions:
    """model: 'uwsim' (default) or 'realistic'; noise False turns every noise and bias off (the
    analytic checks); self_hits is for the ray sensors (UWSim's own-hull hits); gl False turns
    every GL-rendered sensor (range images) off, for nodes without libOSMesa."""
    model: str = "uwsim"
    noise: bool = True
    self_hits: bool = False
    gl: bool = True

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"sensor model '{self.model}' (expected one of {', '.join(MODELS)})")


@dataclass(frozen=True)
class ImuDatasheet:
    """Realistic IMU defaults, of the class of an industrial MEMS AHRS (Xsens MTi-100 series:
    gyro noise density 0.01 deg/s/sqrt(Hz), bias stability 10 deg/h; accelerometer 60 ug/sqrt(Hz),
    15 ug; roll/pitch 0.2 deg). White-noise std per sample = density * sqrt(rate); the bias is a
    random walk of `*_bias_walk` per sqrt(s) (the stability reached after BIAS_CORRELATION_S)."""
    name: str = "Xsens MTi-100 class (industrial MEMS AHRS)"
    orientation_std: float = math.radians(0.2)                 # rad
    gyro_density: float = math.radians(0.01)                   # rad/s/sqrt(Hz)
    gyro_bias_walk: float = math.radians(10.0 / 3600.0) / 10.0  # rad/s/sqrt(s)
    accel_density: float = 60e-6 * 9.80665                     # m/s^2/sqrt(Hz)
    accel_bias_walk: float = 15e-6 * 9.80665 / 10.0            # m/s^2/sqrt(s)


BIAS_CORRELATION_S = 100.0   # the walks above reach the datasheet's bias stability in 100 s


@dataclass(frozen=True)
class PressureDatasheet:
    """Realistic pressure defaults, of the class of a 30 bar piezoresistive transmitter (Keller
    Series 33X: resolution 0.002 % FS = 60 Pa, about 6 mm of water)."""
    name: str = "Keller 33X class (30 bar piezoresistive)"
    std_pa: float = 60.0
    atmosphere_pa: float = P_ATM_PA
    water_density: float = RHO_SEAWATER


@dataclass(frozen=True)
class DvlDatasheet:
    """Realistic DVL defaults, of the class of a 1 MHz navigation DVL (Nortek DVL1000: bottom lock
    0.3-75 m; single-ping velocity std of a few mm/s)."""
    name: str = "Nortek DVL1000 class (1 MHz)"
    std: float = 0.004           # m/s per axis
    max_range: float = 75.0      # m of altitude, bottom lock lost beyond
    min_range: float = 0.3       # m


@dataclass(frozen=True)
class GpsDatasheet:
    """Realistic GPS defaults, of the class of a single-band receiver (u-blox NEO-M8N: 2.5 m CEP,
    about 1.5 m std per horizontal axis). Origin: the scene's nedOrigin, else (0, 0)."""
    name: str = "u-blox NEO-M8N class (single-band GNSS)"
    std_m: float = 1.5
    latitude: float = 0.0
    longitude: float = 0.0


DATASHEETS = {"imu": ImuDatasheet(), "pressure": PressureDatasheet(), "dvl": DvlDatasheet(),
              "gps": GpsDatasheet()}


# --------------------------------------------------------------------------------------------
# Samples: one frozen dataclass per (kind, model), fields = its CSV fields
# --------------------------------------------------------------------------------------------
FIELDS: dict[tuple[str, str], tuple[str, ...]] = {
    ("imu", "uwsim"): ("qx", "qy", "qz", "qw"),
    ("imu", "realistic"): ("qx", "qy", "qz", "qw", "wx", "wy", "wz", "ax", "ay", "az"),
    ("pressure", "uwsim"): ("pressure",),
    ("pressure", "realistic"): ("pressure",),
    ("gps", "uwsim"): ("x", "y"),
    ("gps", "realistic"): ("latitude", "longitude"),
    ("dvl", "uwsim"): ("vx", "vy", "vz"),
    ("dvl", "realistic"): ("vx", "vy", "vz", "ux", "uy", "uz", "valid"),
    ("force", "uwsim"): ("fx", "fy", "fz", "tx", "ty", "tz"),
    ("force", "realistic"): ("fx", "fy", "fz", "tx", "ty", "tz"),
    ("contact", "uwsim"): ("contact",),
    ("contact", "realistic"): ("contact",),
}


@dataclass(frozen=True)
class SensorSample:
    """Base of every sample: `stamp` (s of simulated time) and `frame_id`; the subclasses of
    `sample_class` add the sensor's fields (floats) as attributes."""
    stamp: float
    frame_id: str

    def values(self) -> tuple[float, ...]:
        return tuple(getattr(self, f) for f in self.FIELDS)   # type: ignore[attr-defined]


_SAMPLE_CLASSES: dict = {}


def sample_class(kind: str, model: str, fields: tuple[str, ...] | None = None) -> type:
    """The frozen sample dataclass of (kind, model), e.g. ImuRealisticSample (cached)."""
    key = (kind, model)
    cls = _SAMPLE_CLASSES.get(key)
    if cls is None:
        fields = fields if fields is not None else FIELDS[key]
        name = f"{kind.capitalize()}{model.capitalize()}Sample"
        cls = make_dataclass(name, [(f, float) for f in fields], bases=(SensorSample,), frozen=True,
                             namespace={"FIELDS": fields, "__module__": __name__})
        _SAMPLE_CLASSES[key] = cls
        globals()[name] = cls    # a module attribute, so that samples pickle (sweeps' workers)
    return cls


# --------------------------------------------------------------------------------------------
# What a sensor reads
# --------------------------------------------------------------------------------------------
@dataclass
class StateView:
    """The physics state of one step, as the simulation hands it to `Sensor.sample`.

    poses: entity -> link -> (4,4) world frame (z up, DART's); twists: entity -> link -> (w, v)
    world-frame angular velocity and link-origin velocity; scene_from_world (4,4) (UWSim's
    localized world is the scene frame); gravity (3,) and current (3,) world frame; surface_z (m,
    world); dt (s, one physics step); contact_wrench(entity, link) -> (6,) [force; torque about the
    link origin] world frame, N and N m (NaN when not attributable); in_contact(entity) -> bool;
    cast: see the module docstring; previous: the StateView of the step before (or None)."""
    t: float
    poses: dict
    twists: dict
    scene_from_world: np.ndarray
    gravity: np.ndarray
    current: np.ndarray
    surface_z: float
    dt: float
    contact_wrench: Callable | None = None
    in_contact: Callable | None = None
    cast: Callable | None = None
    previous: "StateView | None" = None

    def sensor_pose(self, entity: str, link: str, mount: np.ndarray) -> np.ndarray:
        """(4,4) sensor frame in the world frame."""
        return self.poses[entity][link] @ mount

    def point_velocity(self, entity: str, link: str, point_world) -> np.ndarray:
        """(3,) world-frame velocity of a point fixed to the link: v + w x r."""
        w, v = self.twists[entity][link]
        r = np.asarray(point_world) - self.poses[entity][link][:3, 3]
        return v + _cross(w, r)


def _cross(a, b) -> np.ndarray:
    """a x b of two (3,) arrays (np.cross costs about 10x this for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _seed_rng(seed: int, vehicle: str, name: str) -> np.random.Generator:
    # crc32 of the names: stable across runs and Python versions (hash() is salted)
    return np.random.default_rng([int(seed), zlib.crc32(vehicle.encode()), zlib.crc32(name.encode())])


class Sensor:
    """One scene sensor (see the module docstring). Subclasses set `kind`, `msg_type` and
    implement `_measure(view) -> dict of field values` and `ros_message(sample)`."""
    kind = ""
    msg_type = ""
    needs_previous = False

    def __init__(self, vehicle: str, name: str, link: str, mount: np.ndarray, *, rate: float = DEFAULT_RATE_HZ,
                 topic: str | None = None, std: float = 0.0, model: str = "uwsim", noise: bool = True,
                 seed: int = 0, line: int = 0):
        self.vehicle, self.name, self.link = vehicle, name, link
        self.mount = np.asarray(mount, dtype=float)
        self.rate, self.topic, self.model, self.line = float(rate), topic, model, line
        self.noise = noise
        self.std = float(std) if noise else 0.0
        self.frame_id = f"{vehicle}/{name}"
        self.rng = _seed_rng(seed, vehicle, name)
        self.sample_cls = sample_class(self.kind, model)
        self.fields = self.sample_cls.FIELDS

    @property
    def key(self) -> tuple[str, str]:
        return (self.vehicle, self.name)

    def sample(self, view: StateView, t: float) -> SensorSample:
        return self.sample_cls(stamp=float(t), frame_id=self.frame_id, **self._measure(view))

    def values(self, s: SensorSample) -> tuple[float, ...]:
        return s.values()

    def nan_values(self) -> tuple[float, ...]:
        return (math.nan,) * len(self.fields)

    def _white(self, std: float, n: int = 3) -> np.ndarray:
        """n draws of N(0, std); no draw when std is 0 (noise-free channels cost nothing)."""
        return self.rng.normal(0.0, std, n) if std > 0.0 else np.zeros(n)

    def _pose(self, view: StateView) -> np.ndarray:
        return view.sensor_pose(self.vehicle, self.link, self.mount)

    def _measure(self, view: StateView) -> dict:
        raise NotImplementedError

    def ros_message(self, s: SensorSample) -> dict | None:
        raise NotImplementedError


def _diag3(v: float) -> tuple[float, ...]:
    """A 3x3 covariance v I, row-major (ROS float64[9])."""
    return (v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v)


def _noisy_rotation(R: np.ndarray, n: np.ndarray) -> np.ndarray:
    """UWSim's IMU noise: N R with N = Rz(n3) Ry(n2) Rx(n1), on the reference (world) side."""
    return rpy_rotation(n) @ R if n.any() else R


class Imu(Sensor):
    """uwsim: orientation of the sensor frame in the scene frame (no gyro, no accelerometer).
    realistic: + angular velocity (sensor frame) and specific force a - g (sensor frame: +g up
    at rest), white noise and a bias random walk (ImuDatasheet; a scene std > 0 sets the white
    noise of every channel, in its own unit)."""
    kind, msg_type = "imu", "sensor_msgs/Imu"

    def __init__(self, *a, datasheet: ImuDatasheet = ImuDatasheet(), **kw):
        super().__init__(*a, **kw)
        self.needs_previous = self.model == "realistic"
        ds, on = datasheet, self.noise
        if self.model == "realistic":
            given = self.std > 0.0
            sq = math.sqrt(self.rate)
            self.q_std = self.std if given else (ds.orientation_std if on else 0.0)
            self.g_std = self.std if given else (ds.gyro_density * sq if on else 0.0)
            self.a_std = self.std if given else (ds.accel_density * sq if on else 0.0)
            self.g_walk = ds.gyro_bias_walk if on else 0.0
            self.a_walk = ds.accel_bias_walk if on else 0.0
        else:
            self.q_std = self.std
        self.gyro_bias = np.zeros(3)
        self.accel_bias = np.zeros(3)
        self._last_t: float | None = None

    def _measure(self, view: StateView) -> dict:
        T = self._pose(view)
        R_scene = view.scene_from_world[:3, :3] @ T[:3, :3]
        qx, qy, qz, qw = matrix_quaternion(_noisy_rotation(R_scene, self._white(self.q_std)))
        out = {"qx": qx, "qy": qy, "qz": qz, "qw": qw}
        if self.model != "realistic":
            return out
        dt_walk = 0.0 if self._last_t is None else view.t - self._last_t
        self._last_t = view.t
        if dt_walk > 0.0:
            self.gyro_bias = self.gyro_bias + self._white(self.g_walk * math.sqrt(dt_walk))
            self.accel_bias = self.accel_bias + self._white(self.a_walk * math.sqrt(dt_walk))
        R = T[:3, :3]
        w_world = view.twists[self.vehicle][self.link][0]
        gyro = R.T @ w_world + self.gyro_bias + self._white(self.g_std)
        acc = np.zeros(3)
        prev = view.previous
        if prev is not None:   # the integrator's own acceleration over the last physics step
            p_now = T[:3, 3]
            p_before = prev.sensor_pose(self.vehicle, self.link, self.mount)[:3, 3]
            acc = (view.point_velocity(self.vehicle, self.link, p_now)
                   - prev.point_velocity(self.vehicle, self.link, p_before)) / (view.t - prev.t)
        spec = R.T @ (acc - view.gravity) + self.accel_bias + self._white(self.a_std)
        out.update(wx=gyro[0], wy=gyro[1], wz=gyro[2], ax=spec[0], ay=spec[1], az=spec[2])
        return {k: float(v) for k, v in out.items()}

    def ros_message(self, s) -> dict:
        # UWSim: orientation covariance std^2, the rest (and its covariances) 0
        msg = {"orientation": (s.qx, s.qy, s.qz, s.qw), "orientation_covariance": _diag3(self.q_std ** 2)}
        if self.model == "realistic":
            msg.update(angular_velocity=(s.wx, s.wy, s.wz), angular_velocity_covariance=_diag3(self.g_std ** 2),
                       linear_acceleration=(s.ax, s.ay, s.az),
                       linear_acceleration_covariance=_diag3(self.a_std ** 2))
        return msg


class Pressure(Sensor):
    """uwsim: the sensor origin's scene-frame z in metres, verbatim (UWSim's 'pressure': negative
    in a z-up scene) + N(0, std). realistic: absolute pressure in Pa, atmosphere + rho g depth
    below the surface (depth >= 0) + N(0, std or the datasheet's), as sensor_msgs/FluidPressure."""
    kind = "pressure"

    def __init__(self, *a, datasheet: PressureDatasheet = PressureDatasheet(), **kw):
        super().__init__(*a, **kw)
        self.ds = datasheet
        if self.model == "realistic":
            self.msg_type = "sensor_msgs/FluidPressure"
            self.p_std = self.std if self.std > 0.0 else (datasheet.std_pa if self.noise else 0.0)
        else:
            self.msg_type = "underwater_sensor_msgs/Pressure"
            self.p_std = self.std

    def _measure(self, view: StateView) -> dict:
        p_world = self._pose(view)[:3, 3]
        if self.model == "realistic":
            depth = max(0.0, view.surface_z - float(p_world[2]))
            g = float(np.linalg.norm(view.gravity))
            value = self.ds.atmosphere_pa + self.ds.water_density * g * depth
        else:
            value = float((view.scene_from_world @ np.append(p_world, 1.0))[2])
        return {"pressure": value + float(self._white(self.p_std, 1)[0])}

    def ros_message(self, s) -> dict:
        if self.model == "realistic":
            return {"fluid_pressure": s.pressure, "variance": self.p_std ** 2}
        return {"pressure": s.pressure}


class Gps(Sensor):
    """A fix only within GPS_GATE_M of the surface (world z > surface - 0.5 m, UWSim's gate);
    deeper the fields are NaN and nothing is published. uwsim: scene-frame x, y + N(0, std) in the
    latitude and longitude fields (metres). realistic: a geodetic fix (deg) from the origin
    (nedOrigin) on the WGS84 ellipsoid's local radii, the world frame read as ENU (x east, y north),
    noise std m per horizontal axis (GpsDatasheet)."""
    kind, msg_type = "gps", "sensor_msgs/NavSatFix"

    def __init__(self, *a, datasheet: GpsDatasheet = GpsDatasheet(), origin: tuple[float, float] | None = None,
                 **kw):
        super().__init__(*a, **kw)
        self.origin = origin if origin is not None else (datasheet.latitude, datasheet.longitude)
        if self.model == "realistic":
            self.m_std = self.std if self.std > 0.0 else (datasheet.std_m if self.noise else 0.0)
        else:
            self.m_std = self.std
        lat0 = math.radians(self.origin[0])
        e2 = WGS84_F * (2.0 - WGS84_F)
        s2 = 1.0 - e2 * math.sin(lat0) ** 2
        self._r_north = WGS84_A * (1.0 - e2) / s2 ** 1.5          # meridian radius (m)
        self._r_east = WGS84_A / math.sqrt(s2) * math.cos(lat0)   # parallel radius (m)

    def _measure(self, view: StateView) -> dict:
        p_world = self._pose(view)[:3, 3]
        a, b = self.fields
        if not -(float(p_world[2]) - view.surface_z) < GPS_GATE_M:
            return {a: math.nan, b: math.nan}
        n = self._white(self.m_std, 2)
        if self.model == "realistic":
            east, north = float(p_world[0]) + n[0], float(p_world[1]) + n[1]
            return {a: self.origin[0] + math.degrees(north / self._r_north),
                    b: self.origin[1] + math.degrees(east / self._r_east)}
        p = view.scene_from_world @ np.append(p_world, 1.0)
        return {a: float(p[0]) + n[0], b: float(p[1]) + n[1]}

    def ros_message(self, s) -> dict | None:
        a, b = self.fields
        lat, lon = getattr(s, a), getattr(s, b)
        if math.isnan(lat):
            return None
        return {"status": {"status": 0, "service": 1}, "latitude": lat, "longitude": lon, "altitude": 0.0,
                "position_covariance": _diag3(self.m_std ** 2), "position_covariance_type": 2}


class Dvl(Sensor):
    """Velocity over ground of the sensor point (v + w x r), in the sensor frame, instantaneous
    (UWSim's finite difference between publish calls, with its first-sample spike, is fixed),
    + N(0, std). realistic: bottom track only while the altitude (a cast straight down, when the
    simulation has a cast) is within DvlDatasheet's range, else vx vy vz NaN and valid 0; water
    track ux uy uz = velocity relative to the current, in the sensor frame."""
    kind, msg_type = "dvl", "underwater_sensor_msgs/DVL"

    def __init__(self, *a, datasheet: DvlDatasheet = DvlDatasheet(), **kw):
        super().__init__(*a, **kw)
        self.ds = datasheet
        if self.model == "realistic":
            self.v_std = self.std if self.std > 0.0 else (datasheet.std if self.noise else 0.0)
        else:
            self.v_std = self.std
        self.altitude = math.nan     # of the last sample (realistic, with a cast)

    def _measure(self, view: StateView) -> dict:
        T = self._pose(view)
        R = T[:3, :3]
        v_world = view.point_velocity(self.vehicle, self.link, T[:3, 3])
        v = R.T @ v_world + self._white(self.v_std)
        if self.model != "realistic":
            return {"vx": float(v[0]), "vy": float(v[1]), "vz": float(v[2])}
        u = R.T @ (v_world - view.current) + self._white(self.v_std)
        valid = True
        if view.cast is not None:
            h = float(view.cast(T[None, :3, 3], np.array([[0.0, 0.0, -1.0]]), self.ds.max_range,
                                 exclude=self.vehicle)[0])   # not its own hull
            self.altitude = h
            valid = self.ds.min_range <= h <= self.ds.max_range
        if not valid:
            v = np.full(3, math.nan)
        return {"vx": float(v[0]), "vy": float(v[1]), "vz": float(v[2]), "ux": float(u[0]),
                "uy": float(u[1]), "uz": float(u[2]), "valid": 1.0 if valid else 0.0}

    def ros_message(self, s) -> dict:
        # UWSim fills bi_* only; realistic adds the water track (wi_*), the altitude and the status
        msg = {"bi_x_axis": s.vx, "bi_y_axis": s.vy, "bi_z_axis": s.vz}
        if self.model == "realistic":
            msg.update(wi_x_axis=s.ux, wi_y_axis=s.uy, wi_z_axis=s.uz,
                       bi_status="A" if s.valid else "V", wi_status="A",
                       bd_range=self.altitude)
        return msg


class Force(Sensor):
    """ForceSensor: the physical contact wrench on its `target` link (force and torque of every
    contact, about the link origin), in the frame R_link R(offsetr) UWSim uses; not UWSim's
    Bullet-copy deltas nor its torque / 10. NaN when the physics cannot attribute the entity's
    contacts to the link (physics_dart.contact_wrenches). No noise (UWSim has none)."""
    kind, msg_type = "force", "geometry_msgs/WrenchStamped"

    def _measure(self, view: StateView) -> dict:
        w = np.asarray(view.contact_wrench(self.vehicle, self.link), dtype=float)
        R = self._pose(view)[:3, :3]
        f, t = R.T @ w[:3], R.T @ w[3:]
        return dict(zip(self.fields, map(float, (*f, *t))))

    def ros_message(self, s) -> dict:
        return {"wrench": {"force": (s.fx, s.fy, s.fz), "torque": (s.tx, s.ty, s.tz)}}


class Contact(Sensor):
    """contactSensorToROS: 1 while any contact point involves the named entity (any of its links),
    as std_msgs/Bool (UWSim's manifold test; its body0-only pointer bug is fixed)."""
    kind, msg_type = "contact", "std_msgs/Bool"

    def _measure(self, view: StateView) -> dict:
        return {"contact": 1.0 if view.in_contact(self.vehicle) else 0.0}

    def ros_message(self, s) -> dict:
        return {"data": bool(s.contact)}


# --------------------------------------------------------------------------------------------
# Building a scene's sensors
# --------------------------------------------------------------------------------------------
INTERFACE_KIND = {"ImuToROSImu": "imu", "PressureSensorToROS": "pressure", "GPSSensorToROS": "gps",
                  "DVLSensorToROS": "dvl", "ForceSensorROS": "force", "contactSensorToROS": "contact"}
_CLASSES = {"imu": Imu, "pressure": Pressure, "gps": Gps, "dvl": Dvl, "force": Force, "contact": Contact}


def mount_transform(position, orientation) -> np.ndarray:
    """(4,4) link -> sensor of a scene sensor's position and orientation (UWSim's PAT: URDF RPY)."""
    return homogeneous(rpy_rotation(orientation), position)


def ned_origin(scene) -> tuple[float, float] | None:
    """(lat, lon) degrees of the scene's <nedOrigin>, or None."""
    from lxml import etree
    for raw in getattr(scene, "raw", ()):
        if raw.tag == "nedOrigin":
            e = etree.fromstring(raw.xml)
            try:
                return float(e.findtext("lat")), float(e.findtext("lon"))
            except (TypeError, ValueError):
                return None
    return None


def _interfaces(scene) -> dict[tuple[str, str], object]:
    """(sensor kind, sensor name) -> its rosInterface (UWSim matches by name across vehicles)."""
    out = {}
    for ri in getattr(scene, "ros_interfaces", ()):
        kind = INTERFACE_KIND.get(getattr(ri, "kind", ""))
        if kind is not None:
            out.setdefault((kind, ri.name), ri)
    return out


def build_sensors(scene, options: SensorOptions = SensorOptions(), seed: int = 0, *,
                  links: dict[str, tuple[str, ...]] | None = None, diag=None) -> list[Sensor]:
    """The non-ray sensors of `scene` (imu, pressureSensor, gpsSensor, dvlSensor, ForceSensor per
    vehicle; contactSensorToROS per named entity), in scene order. links: vehicle -> its link names
    (a sensor on an unknown link is dropped with a warning, as UWSim does); None: not checked."""
    ifaces = _interfaces(scene)
    origin = ned_origin(scene)
    out: list[Sensor] = []

    def add(kind, vehicle, name, link, mount, std, line):
        if links is not None and link not in links.get(vehicle, ()):
            if diag is not None:
                diag.warn(scene.path, line, f"{kind} sensor '{name}' of vehicle '{vehicle}': no link "
                          f"'{link}' (links: {', '.join(links.get(vehicle, ())) or 'none'}): dropped")
            return
        ri = ifaces.get((kind, name))
        kw = dict(rate=float(ri.rate) if ri is not None and ri.rate else DEFAULT_RATE_HZ,
                  topic=ri.topic if ri is not None else None, std=std, model=options.model,
                  noise=options.noise, seed=seed, line=line)
        if kind == "gps":
            kw["origin"] = origin
        out.append(_CLASSES[kind](vehicle, name, link, mount, **kw))

    for v in scene.vehicles:
        for kind, items in (("imu", v.imus), ("pressure", v.pressure_sensors), ("gps", v.gps_sensors),
                            ("dvl", v.dvl_sensors)):
            for s in items:
                add(kind, v.name, s.name, s.relative_to, mount_transform(s.position, s.orientation), s.std,
                    s.line)
        for s in v.force_sensors:
            add("force", v.name, s.name, s.target, mount_transform((0.0, 0.0, 0.0), s.offsetr), 0.0, s.line)
    for (kind, name), ri in ifaces.items():
        if kind == "contact":
            rate = float(ri.rate) if ri.rate else DEFAULT_RATE_HZ
            out.append(Contact(name, "contact", "", np.eye(4), rate=rate, topic=ri.topic, model=options.model,
                               noise=False, seed=seed, line=ri.line))
    return out


# --------------------------------------------------------------------------------------------
# Scheduling: due physics steps
# --------------------------------------------------------------------------------------------
def _step_of(t: float, rate: float) -> int:
    """First physics step with step / rate >= t (the simulation's rule, float-robust)."""
    return max(0, math.ceil(t * rate - 1e-9 * max(1.0, t * rate)))


@dataclass
class SensorSchedule:
    """Due physics steps of a set of sensors: tick k of a sensor at rate f is the first step with
    step / physics_rate >= k / f. `next_stop()` is the next step at which the loop must stop (a
    tick, or the step before one for sensors that read `previous`); `due(s)` the sensors to
    sample at step s (each advanced to its next tick)."""
    sensors: list
    physics_rate: float
    _ticks: list = field(default_factory=list)

    def __post_init__(self) -> None:
        self._ticks = [0] * len(self.sensors)

    def _step(self, i: int) -> int:
        return _step_of(self._ticks[i] / self.sensors[i].rate, self.physics_rate)

    def next_stop(self, step: int) -> int | float:
        """The first step after `step` at which a sensor is due or reads `previous` (inf: none)."""
        best = math.inf
        for i, s in enumerate(self.sensors):
            k = self._step(i)
            for c in ((k - 1, k) if s.needs_previous else (k,)):
                if step < c < best:
                    best = c
        return best

    def wants_previous(self, step: int) -> bool:
        """True when a sensor due at step + 1 reads the state of `step`."""
        return any(s.needs_previous and self._step(i) == step + 1 for i, s in enumerate(self.sensors))

    def due(self, step: int) -> list:
        out = []
        for i, s in enumerate(self.sensors):
            if self._step(i) <= step:
                out.append(s)
                while self._step(i) <= step:
                    self._ticks[i] += 1
        return out
