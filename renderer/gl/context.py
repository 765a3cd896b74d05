"""The one place a GL context is made: standalone EGL (llvmpipe on CPUs, the GPU's driver else)."""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os
from typing import Any, ParamSpec, TypeVar

import moderngl

from renderer.errors import GpuError
from renderer.interrupts import held

REQUIRED_GL = 430  # storage buffers hold the balloons' lights
_P = ParamSpec("_P")
_R = TypeVar("_R")
_EGL_FIX = (
    "install Mesa's EGL: sudo apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri"
    " (or run `make setup`)"
)


@held
def create_context(device: int | None = None) -> moderngl.Context:
    """A headless OpenGL ≥ 4.3 core context; `device` picks an EGL device by index."""
    kwargs: dict[str, Any] = {"standalone": True, "backend": "egl", "require": REQUIRED_GL}
    if device is not None:
        kwargs["device_index"] = device
    try:
        ctx = moderngl.create_context(**kwargs)
    except Exception as exc:  # glcontext raises bare Exceptions with EGL's words
        hint = _EGL_FIX if not ctypes.util.find_library("EGL") else "check `cappa info`"
        raise GpuError(
            f"cannot create an EGL OpenGL {REQUIRED_GL // 100}.{REQUIRED_GL % 100 // 10}"
            f" context: {exc}; {hint}"
        ) from None
    ctx.gc_mode = "context_gc"  # objects dropped by Python are freed by ctx.gc(), in this thread
    return ctx


def context_info(ctx: moderngl.Context) -> dict[str, Any]:
    return {
        "vendor": ctx.info["GL_VENDOR"],
        "renderer": ctx.info["GL_RENDERER"],
        "version": ctx.info["GL_VERSION"],
        "max_samples": ctx.max_samples,
    }


@functools.cache
def _proc_address(name: str) -> int | None:
    """An EGL or GL entry point by name (eglGetProcAddress: EGL 1.5 gives core GL functions too),
    from the libEGL glcontext loads; None where there is none."""
    library = os.environ.get("GLCONTEXT_LINUX_LIBEGL") or ctypes.util.find_library("EGL")
    if not library:
        return None
    try:
        get = ctypes.CDLL(library).eglGetProcAddress
    except (OSError, AttributeError):
        return None
    get.restype = ctypes.c_void_p
    get.argtypes = [ctypes.c_char_p]
    address: int | None = get(name.encode())
    return address


def gl_function(name: str, restype: Any, *argtypes: Any) -> Any:
    """A GL function moderngl does not wrap, for the current context."""
    address = _proc_address(name)
    if not address:
        raise GpuError(f"the GL driver has no {name}")
    return ctypes.CFUNCTYPE(restype, *argtypes)(address)


def egl_devices() -> list[dict[str, Any]]:
    """The EGL devices the driver offers (EGL_EXT_device_enumeration), with DRM paths if known."""
    query_ptr = _proc_address("eglQueryDevicesEXT")
    string_ptr = _proc_address("eglQueryDeviceStringEXT")
    if not query_ptr:
        return []
    query = ctypes.CFUNCTYPE(
        ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int)
    )(query_ptr)
    count = ctypes.c_int(0)
    if not query(0, None, ctypes.byref(count)):
        return []
    handles = (ctypes.c_void_p * count.value)()
    query(count.value, handles, ctypes.byref(count))
    describe = None
    if string_ptr:
        describe = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)(string_ptr)
    devices = []
    for index in range(count.value):
        entry: dict[str, Any] = {"index": index}
        if describe:
            extensions = describe(handles[index], 0x3055) or b""  # EGL_EXTENSIONS
            entry["extensions"] = extensions.decode().split()
            if "EGL_EXT_device_drm" in entry["extensions"]:
                path = describe(handles[index], 0x3233)  # EGL_DRM_DEVICE_FILE_EXT
                entry["drm"] = path.decode() if path else None
            entry["software"] = "EGL_MESA_device_software" in entry["extensions"]
        devices.append(entry)
    return devices
