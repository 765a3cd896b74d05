"""What this machine gives cappa's GPU work, for `cappa info` and `--jobs auto`: the GL context on
a device and the EGL devices there are."""

from __future__ import annotations

from typing import Any

from renderer.gl.context import context_info, create_context, egl_devices

__all__ = ["egl_devices", "gl_info"]


def gl_info(device: int | None = None) -> dict[str, Any]:
    """Renderer, vendor, version and MSAA limit of a fresh context on `device` (a GpuError, one
    line, where none can be made)."""
    ctx = create_context(device)
    try:
        return context_info(ctx)
    finally:
        ctx.release()
