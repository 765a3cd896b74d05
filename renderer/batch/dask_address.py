"""A Dask scheduler address, checked before Dask sees it: Dask answers a malformed one with a
traceback (ValueError, TypeError) or a 20-second wait, a user wants one line at once."""

from __future__ import annotations

import re

from renderer.errors import SceneError

SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_LABEL = r"[A-Za-z0-9_](?:[A-Za-z0-9_-]{0,61}[A-Za-z0-9_])?"
_ADDRESS = re.compile(
    rf"(?:(?P<scheme>[A-Za-z]+)://)?"
    rf"(?P<host>{_LABEL}(?:\.{_LABEL})*|\[[0-9A-Fa-f:.]+\])"
    rf"(?::(?P<port>[0-9]{{1,5}}))?",
    re.ASCII,
)
EXAMPLE = "tcp://HOST:8786"


def scheduler_address(flag: str | None, env: str | None) -> str:
    """The address from --scheduler, else from $DASK_SCHEDULER_ADDRESS, well formed."""
    address, origin = (flag, "--scheduler") if flag else (env, "$DASK_SCHEDULER_ADDRESS")
    if not address:
        raise SceneError("--executor dask needs --scheduler ADDRESS or DASK_SCHEDULER_ADDRESS")
    shown = ascii(address) if len(address) <= 80 else ascii(address[:77] + "...")
    match = _ADDRESS.fullmatch(address) if len(address) <= 255 else None
    if match is None:
        raise SceneError(f"{origin} {shown}: not a scheduler address (expected {EXAMPLE})")
    scheme, port = match["scheme"], match["port"]
    if scheme is not None and scheme.lower() not in SCHEMES:
        raise SceneError(f"{origin} {shown}: unknown protocol '{scheme}' ({', '.join(SCHEMES)})")
    if port is not None and not 1 <= int(port) <= 65535:
        raise SceneError(f"{origin} {shown}: port {port} is not in 1..65535")
    return address
