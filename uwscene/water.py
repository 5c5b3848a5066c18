"""Underwater image formation in numpy: the reference of the renderer's shader math.

Two models, chosen per renderer (`water_model=`):

* ``"uwsim"`` reproduces UWSim / osgOcean's default scene shader (docs/image_formation.md,
  section 2)::

      lit  = lightRate * (amb*a + diff*max(N.L,0)*a + [N.L > 0] spec*max(R.E,0)^2)   (per pixel)
      ext  = exp(-2 * attenuation * d)                  d = |eye - p|      (per channel)
      c    = lit * ext + color * (1 - ext * exp(-0.001 * h))    h = max(surface_z - p.z, 0)
      out  = mix(fog_color, c, exp(-(fog_density * z_clip)^2))

  with z_clip the clip-space z of the fragment (gl_Position.z, what osgOcean's fog uses).
  The background (nothing hit) is the fog colour.

* ``"jerlov"`` is a physically based single-scattering model (Akkaynak-Treibitz form) with
  per-channel absorption a and scattering b (Stonefish's Jerlov table; docs/image_formation.md,
  section 3), c = a + b::

      E(h) = lightRate * exp(-c * h)                   downwelling sun irradiance at depth h
      J    = shading(albedo) * E(h_p)                  direct signal at the surface point p
      B    = (b / c) * E(h_eye)                        backscatter at infinity (veiling light)
      out  = J * exp(-c d) + B * (1 - exp(-c d))

  No fog; the background is B. This is the standard image-formation model with the
  downwelling attenuation coefficient taken equal to c (a simplification: K_d < c in real water).

* ``"none"``: what UWSim draws with simParams disableShaders=1 (no scattering, no fog, no silt):
  ``out = lit``; the background stays the fog colour. Chosen by `from_scene`, not by users.

The renderer evaluates the distance/depth terms (ext and in-scattering; for jerlov the two
transmittances) per vertex and interpolates them, as osgOcean's computeScattering does, and the
lighting and fog per pixel; on a finely tessellated surface it matches these functions to within
rounding (tests/test_render.py::test_shader_matches_water_py).

Colours are linear floats in [0, 1] (the shader writes them to an 8-bit buffer unchanged:
`to_uint8`). Points and directions are in the OSG world frame (z up, surface at surface_z).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Direction towards UWSim's sun (OSG world, unit vector).
SUN_DIRECTION = np.array([326.573, 1212.99, 1275.19]) / np.linalg.norm([326.573, 1212.99, 1275.19])
AMBIENT = 0.3
DIFFUSE = 191.0 / 255.0
SPECULAR = 0.1
SPECULAR_EXPONENT = 2.0
#: osgOcean's in-scattering depth constant kd (1/m) in exp(-kd * h).
INSCATTER_DEPTH_K = 0.001

#: Jerlov water types decoded from Stonefish's table (docs/image_formation.md, s. 3): type -> (a, b), 1/m RGB.
JERLOV_TABLE = {
    0.0: ((0.460, 0.062, 0.018), (0.0008, 0.0017, 0.0042)),
    0.2: ((0.461, 0.062, 0.024), (0.031, 0.038, 0.050)),
    1.0: ((0.621, 0.348, 1.055), (2.17, 3.12, 4.56)),
}
JERLOV_DEFAULT_TYPE = 0.2
WATER_MODELS = ("uwsim", "jerlov")
_KINDS = WATER_MODELS + ("none",)


def jerlov_coefficients(water_type: float) -> tuple[np.ndarray, np.ndarray]:
    """(a, b), each (3,) 1/m RGB, linearly interpolated between the table's rows (type in [0, 1])."""
    if not 0.0 <= water_type <= 1.0:
        raise ValueError(f"Jerlov water type {water_type} outside [0, 1]")
    keys = sorted(JERLOV_TABLE)
    a_rows = np.array([JERLOV_TABLE[k][0] for k in keys])
    b_rows = np.array([JERLOV_TABLE[k][1] for k in keys])
    a = np.array([np.interp(water_type, keys, a_rows[:, i]) for i in range(3)])
    b = np.array([np.interp(water_type, keys, b_rows[:, i]) for i in range(3)])
    return a, b


@dataclass(frozen=True)
class WaterModel:
    """Everything the shader's water stage needs (uniforms), from a scene's oceanState."""
    kind: str = "uwsim"
    fog_density: float = 0.1
    fog_color: tuple[float, float, float] = (0.0, 0.05, 0.3)
    diffuse: tuple[float, float, float] = (0.0, 0.05, 0.3)
    attenuation: tuple[float, float, float] = (0.015, 0.0075, 0.005)
    surface_z: float = 0.0
    light_rate: float = 1.0
    absorption: tuple[float, float, float] = JERLOV_TABLE[JERLOV_DEFAULT_TYPE][0]
    scattering: tuple[float, float, float] = JERLOV_TABLE[JERLOV_DEFAULT_TYPE][1]

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise ValueError(f"unknown water model {self.kind!r} (valid: {', '.join(WATER_MODELS)})")

    @classmethod
    def from_scene(cls, scene, kind: str = "uwsim", jerlov_type: float = JERLOV_DEFAULT_TYPE) -> "WaterModel":
        """From `scene.ocean` (OceanState) and `scene.sim` (light_rate; disable_shaders -> "none")."""
        o = scene.ocean
        if getattr(scene.sim, "disable_shaders", 0):
            kind = "none"
        a, b = jerlov_coefficients(jerlov_type)
        return cls(kind=kind, fog_density=float(o.fog.density), fog_color=tuple(map(float, o.fog.color)),
                   diffuse=tuple(map(float, o.color)), attenuation=tuple(map(float, o.attenuation)),
                   surface_z=float(o.ocean_surface_height), light_rate=float(scene.sim.light_rate),
                   absorption=tuple(a), scattering=tuple(b))

    def background(self, eye_z: float) -> np.ndarray:
        """(3,) colour where nothing is hit, for an eye at world height eye_z."""
        if self.kind in ("uwsim", "none"):
            return np.asarray(self.fog_color, dtype=float)
        a, b = np.asarray(self.absorption), np.asarray(self.scattering)
        c = a + b
        return (b / c) * self.light_rate * np.exp(-c * max(self.surface_z - eye_z, 0.0))


def lighting(albedo: np.ndarray, normal: np.ndarray, point: np.ndarray, eye: np.ndarray,
             light_rate: float = 1.0) -> np.ndarray:
    """UWSim's sun lighting. albedo (N,3), normal (N,3) unit world, point (N,3), eye (3,) -> (N,3)."""
    n = np.asarray(normal, dtype=float)
    ndl = n @ SUN_DIRECTION
    e = np.asarray(eye, dtype=float) - point
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    r = 2.0 * ndl[:, None] * n - SUN_DIRECTION          # reflect(-L, N)
    spec = np.maximum(np.sum(r * e, axis=-1), 0.0) ** SPECULAR_EXPONENT
    lit = albedo * (AMBIENT + DIFFUSE * np.maximum(ndl, 0.0))[:, None]
    lit = lit + np.where(ndl > 0.0, SPECULAR * spec, 0.0)[:, None]
    return light_rate * lit


def apply_water(lit: np.ndarray, point: np.ndarray, eye: np.ndarray, clip_z: np.ndarray,
                model: WaterModel) -> np.ndarray:
    """Water stage on lit colours. lit (N,3), point (N,3) world, eye (3,), clip_z (N,) -> (N,3).

    For the jerlov model `lit` must be the shading WITHOUT light_rate (it is in E(h))."""
    if model.kind == "none":
        return np.asarray(lit, dtype=float)
    point = np.asarray(point, dtype=float)
    d = np.linalg.norm(point - np.asarray(eye, dtype=float), axis=-1)[:, None]
    h = np.maximum(model.surface_z - point[:, 2], 0.0)[:, None]
    if model.kind == "uwsim":
        ext = np.exp(-2.0 * np.asarray(model.attenuation) * d)
        c = lit * ext + np.asarray(model.diffuse) * (1.0 - ext * np.exp(-INSCATTER_DEPTH_K * h))
        f = np.exp(-(model.fog_density * np.asarray(clip_z, dtype=float)) ** 2)[:, None]
        return f * c + (1.0 - f) * np.asarray(model.fog_color)
    a, b = np.asarray(model.absorption), np.asarray(model.scattering)
    cc = a + b
    t = np.exp(-cc * d)
    direct = lit * model.light_rate * np.exp(-cc * h)
    return direct * t + model.background(float(eye[2])) * (1.0 - t)


def shade(albedo: np.ndarray, normal: np.ndarray, point: np.ndarray, eye: np.ndarray,
          clip_z: np.ndarray, model: WaterModel) -> np.ndarray:
    """Final colour (N,3) float of surface points as the renderer computes it (before noise)."""
    rate = 1.0 if model.kind == "jerlov" else model.light_rate
    lit = lighting(np.broadcast_to(albedo, np.shape(point)), normal, point, eye, rate)
    return apply_water(lit, point, eye, clip_z, model)


def clip_z(z_eye: np.ndarray, projection: np.ndarray) -> np.ndarray:
    """Clip-space z (gl_Position.z) of eye-space z values (negative in front) for a (4,4) projection."""
    return projection[2, 2] * np.asarray(z_eye, dtype=float) + projection[2, 3]


def to_uint8(color: np.ndarray) -> np.ndarray:
    """Float colours in [0, 1] -> uint8 the way an 8-bit GL colour buffer stores them."""
    return np.round(np.clip(color, 0.0, 1.0) * 255.0).astype(np.uint8)
