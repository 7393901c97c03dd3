"""Choose MuJoCo's OpenGL backend, once, before MuJoCo is imported: ``choose_backend()``.

MuJoCo binds its GL backend at ``import mujoco`` (PyOpenGL binds its platform once), so
the programs that render (the ``twin`` command, the benches, the tests) call
``choose_backend()`` first; importing ``twin`` does nothing. ``MUJOCO_GL`` is honoured when
set, with no check. Otherwise EGL is checked in this process, without binding anything
(``ctypes`` opens libEGL and initialises a display of the EGL device platform, which is
what ``mujoco.egl`` uses); only when that fails is OSMesa tried in a child process. The
choice is written to ``MUJOCO_GL`` so child processes agree. When neither works, rendering
is disabled and ``require_rendering`` raises ``NoGLBackend`` with the Debian packages to
install; physics still runs.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
import subprocess
import sys

DEBIAN_PACKAGES = {"egl": "libegl1 libgl1 libegl-mesa0", "osmesa": "libosmesa6"}
_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco/>')\n"
    "mujoco.Renderer(m, 8, 8).render()\n"
)
_DISABLED = ("off", "disable", "disabled", "false", "0")
_EGL_PLATFORM_DEVICE_EXT = 0x313F
_MAX_EGL_DEVICES = 16
_failures: dict[str, str] = {}


class NoGLBackend(RuntimeError):
    """No OpenGL backend can render offscreen."""


def egl_works() -> bool:
    """An EGL device display initialises in this process (libEGL through ``ctypes``; nothing is bound).

    The display is not terminated: EGL displays are one per device and process, and MuJoCo's
    contexts live on the same one.
    """
    name = ctypes.util.find_library("EGL") or "libEGL.so.1"
    try:
        egl = ctypes.CDLL(name)
    except OSError as err:
        _failures["egl"] = str(err)
        return False
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    query_address = egl.eglGetProcAddress(b"eglQueryDevicesEXT")
    display_address = egl.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
    if not (query_address and display_address):
        _failures["egl"] = f"{name} has no EGL device platform (EGL_EXT_device_enumeration)"
        return False
    query_devices = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p),
                                     ctypes.POINTER(ctypes.c_int))(query_address)
    platform_display = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p,
                                        ctypes.c_void_p)(display_address)
    egl.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    devices, count = (ctypes.c_void_p * _MAX_EGL_DEVICES)(), ctypes.c_int(0)
    if not query_devices(_MAX_EGL_DEVICES, devices, ctypes.byref(count)):
        _failures["egl"] = "eglQueryDevicesEXT failed"
        return False
    for device in devices[:count.value]:
        display = platform_display(_EGL_PLATFORM_DEVICE_EXT, device, None)
        if display and egl.eglInitialize(display, None, None):
            return True  # left initialised: the display is the process's, shared with mujoco.egl
    _failures["egl"] = f"no EGL device display initialises ({count.value} devices)"
    return False


def _probe(backend: str) -> bool:
    """Render 8x8 pixels with ``backend`` in a child process."""
    env = dict(os.environ, MUJOCO_GL=backend)
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                             text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as err:
        _failures[backend] = str(err)
        return False
    if out.returncode != 0:
        lines = out.stderr.strip().splitlines()
        _failures[backend] = lines[-1] if lines else f"exit code {out.returncode}"
    return out.returncode == 0


def choose_backend() -> str:
    """The backend MuJoCo will use: ``MUJOCO_GL`` if set, else EGL if it works here, else OSMesa if
    it works in a child, else ``disable``. Call it before anything imports ``mujoco``.

    Also asks Mesa's software rasteriser to draw in the calling thread
    (``LP_NUM_THREADS=0``): for 80x60 frames its worker threads cost more than they save.
    """
    os.environ.setdefault("LP_NUM_THREADS", "0")
    chosen = os.environ.get("MUJOCO_GL")
    if chosen is not None or "mujoco" in sys.modules:
        return chosen or ""
    chosen = "egl" if egl_works() else "osmesa" if _probe("osmesa") else "disable"
    os.environ["MUJOCO_GL"] = chosen
    return chosen


def require_rendering() -> None:
    """Raise ``NoGLBackend`` with what to install when rendering is disabled."""
    backend = os.environ.get("MUJOCO_GL", "").lower()
    if backend not in _DISABLED:
        return
    tried = "; ".join(f"{b}: {why}" for b, why in _failures.items()) or f"MUJOCO_GL={backend}"
    raise NoGLBackend(
        "no OpenGL backend can render offscreen (" + tried + "). On Debian/Ubuntu install EGL "
        f"(apt-get install {DEBIAN_PACKAGES['egl']}) or OSMesa (apt-get install "
        f"{DEBIAN_PACKAGES['osmesa']}, then MUJOCO_GL=osmesa)."
    )
