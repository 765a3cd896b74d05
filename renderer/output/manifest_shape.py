"""The shape a manifest must have for cappa to trust it (manifest.check): a pydantic model, kept
out of manifest.py so that a render, which only writes manifests, does not import pydantic."""

from __future__ import annotations

from typing import Annotated

import pydantic

from renderer.scene.model import MAX_FRAMES

_FrameKey = Annotated[str, pydantic.Field(pattern="^[0-9]{1,7}$")]
_FrameDigest = Annotated[str, pydantic.Field(pattern="^[0-9a-f]{32}$")]


class _Frames(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(strict=True, extra="forbid")
    first: int = pydantic.Field(ge=0, lt=MAX_FRAMES)
    last: int = pydantic.Field(ge=0, lt=MAX_FRAMES)
    count: int = pydantic.Field(ge=1, le=MAX_FRAMES)

    @pydantic.model_validator(mode="after")
    def _consistent(self) -> _Frames:
        if self.count != self.last - self.first + 1:
            raise ValueError("count is not last - first + 1")
        return self


class _Manifest(pydantic.BaseModel):
    """What cappa reads back from a manifest (the rest is for people)."""

    model_config = pydantic.ConfigDict(strict=True, extra="allow")
    complete: bool
    done: bool | None = None  # (complete: done, and the whole clip)
    frames: _Frames
    total_frames: int | None = pydantic.Field(None, ge=1, le=MAX_FRAMES)
    cappa: str | None = None
    scene_hash: str | None = None
    pass_: str | None = pydantic.Field(None, alias="pass")
    size_bytes: int | None = pydantic.Field(None, ge=0)
    sha256: str | None = pydantic.Field(None, pattern="^[0-9a-f]{64}$")
    started_ns: int | None = pydantic.Field(None, ge=0)  # a sequence's frames are newer
    runs_ns: list[pydantic.NonNegativeInt] | None = None
    frame_sha256: dict[_FrameKey, _FrameDigest] | None = None  # a sequence's frames, by content


def problem(data: object) -> str | None:
    """None if `data` is a manifest cappa can trust the shape of, else the first problem."""
    try:
        _Manifest.model_validate(data)
    except pydantic.ValidationError as exc:
        error = exc.errors()[0]
        where = ".".join(str(p) for p in error["loc"]) or "the top level"
        return f"{where}: {error['msg']}"
    return None
