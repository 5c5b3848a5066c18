"""OSMesa (Mesa llvmpipe) GL 3.3 core context: the renderer's default, display-less backend.

Importing this module sets PYOPENGL_PLATFORM=osmesa before PyOpenGL is imported, and refuses to
work when PyOpenGL was already imported for another platform (PyOpenGL binds its platform once).
The renderer draws into its own framebuffer objects; the OSMesa buffer is a 1x1 placeholder.
"""
from __future__ import annotations

import ctypes
import os
import sys

from .errors import RendererUnavailable

APT_HINT = "apt-get install libosmesa6"


class OSMesaUnavailable(RendererUnavailable):
    """libOSMesa (or PyOpenGL's OSMesa platform) cannot be used: the message names the fix."""


def _select_platform() -> None:
    if "OpenGL" in sys.modules:
        from OpenGL import platform as _platform  # already imported: check what it bound
        name = type(getattr(_platform, "PLATFORM", None)).__name__
        if "osmesa" not in name.lower():
            raise OSMesaUnavailable(f"PyOpenGL was already imported with platform {name} "
                               "(expected OSMesa: import uwscene.render_osmesa before OpenGL, "
                               "or set PYOPENGL_PLATFORM=osmesa)")
    os.environ["PYOPENGL_PLATFORM"] = "osmesa"


_select_platform()
try:
    from OpenGL import GL  # noqa: E402
    from OpenGL import osmesa  # noqa: E402
except Exception as exc:  # PyOpenGL 3.1 raises ImportError/OSError/AttributeError when the lib is absent
    raise OSMesaUnavailable(f"libOSMesa cannot be loaded ({exc}): run '{APT_HINT}'") from exc


def _require_libosmesa() -> None:
    """PyOpenGL 4 imports without libOSMesa (its loader gives None and every entry point becomes a
    null function), so the loaded library itself is checked: the same test holds for 3.1.x."""
    from OpenGL import platform as _platform
    lib = getattr(_platform.PLATFORM, "GL", None)
    if lib is None or not hasattr(lib, "OSMesaCreateContextAttribs"):
        raise OSMesaUnavailable(f"libOSMesa cannot be loaded (no OSMesa library with "
                                f"OSMesaCreateContextAttribs): run '{APT_HINT}'")


_require_libosmesa()


class OSMesaBackend:
    """One OSMesa GL 3.3 core context. `make_current()` before GL calls; `close()` is idempotent."""

    name = "osmesa"

    def __init__(self) -> None:
        attrs = [osmesa.OSMESA_FORMAT, osmesa.OSMESA_RGBA,
                 osmesa.OSMESA_DEPTH_BITS, 24,
                 osmesa.OSMESA_PROFILE, osmesa.OSMESA_CORE_PROFILE,
                 osmesa.OSMESA_CONTEXT_MAJOR_VERSION, 3,
                 osmesa.OSMESA_CONTEXT_MINOR_VERSION, 3, 0]
        _require_libosmesa()
        try:
            self._ctx = osmesa.OSMesaCreateContextAttribs(attrs, None)
        except Exception as exc:  # NullFunctionError, ctypes.ArgumentError: the library is unusable
            raise OSMesaUnavailable(f"OSMesa context creation failed ({exc}): run '{APT_HINT}'") from exc
        if not self._ctx:
            raise OSMesaUnavailable(f"OSMesa could not create a GL 3.3 core context: run '{APT_HINT}' "
                                    "(Mesa >= 11 gives core profiles)")
        self._buf = (ctypes.c_ubyte * 4)()
        self.make_current()

    def make_current(self) -> None:
        if self._ctx is None:
            raise RuntimeError("the OSMesa context is closed")
        if not osmesa.OSMesaMakeCurrent(self._ctx, self._buf, GL.GL_UNSIGNED_BYTE, 1, 1):
            raise OSMesaUnavailable(f"OSMesaMakeCurrent failed: run '{APT_HINT}'")

    def close(self) -> None:
        if getattr(self, "_ctx", None) is not None:
            osmesa.OSMesaDestroyContext(self._ctx)
            self._ctx = None

    def __del__(self):  # pragma: no cover - interpreter shutdown order is not deterministic
        try:
            self.close()
        except Exception:
            pass
