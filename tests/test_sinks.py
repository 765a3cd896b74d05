"""Sinks with synthetic frames: numbering, decoding back, and nothing lost on failure."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from renderer.errors import EncoderError, SceneError
from renderer.sinks import GifSink, Mp4Sink, PngSequence, open_sink


def frames(n: int, w: int = 64, h: int = 48):
    for i in range(n):
        f = np.zeros((h, w, 4), dtype=np.uint8)
        f[..., 0] = i * 20
        f[: h // 2, :, 1] = 200  # top half green: checks the row order
        f[..., 3] = 255
        yield i, f


def test_png_sequence_numbers_frames_from_zero_with_padding(tmp_path):
    sink = PngSequence(tmp_path / "f" / "frame_####.png")
    for i, f in frames(3):
        sink.write(i, f)
    sink.close()
    names = sorted(p.name for p in (tmp_path / "f").iterdir())
    assert names == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    image = iio.imread(tmp_path / "f" / "frame_0002.png")
    assert image.shape == (48, 64, 3) and image[0, 0, 1] == 200 and image[-1, 0, 1] == 0
    assert image[0, 0, 0] == 40


def test_a_folder_output_is_a_png_sequence(tmp_path):
    sink = open_sink(tmp_path, 64, 48, 30)
    assert isinstance(sink, PngSequence) and sink.frame_path(7).name == "frame_0007.png"


def test_mp4_decodes_back_with_count_size_and_fps(tmp_path):
    path = tmp_path / "v.mp4"
    sink = Mp4Sink(path, 64, 48, 24, crf=18, preset="ultrafast")
    for i, f in frames(10):
        sink.write(i, f)
    sink.close()
    decoded = list(iio.imiter(path))
    assert len(decoded) == 10 and decoded[0].shape == (48, 64, 3)
    assert decoded[0][2, 2, 1] > 150 and decoded[0][-3, 2, 1] < 60  # top row first
    meta = iio.immeta(path)
    assert abs(meta["fps"] - 24) < 0.01
    assert not [p for p in tmp_path.iterdir() if "partial" in p.name]


def test_mp4_needs_even_dimensions(tmp_path):
    with pytest.raises(SceneError, match="even"):
        open_sink(tmp_path / "x.mp4", 65, 48, 30)
    assert not list(tmp_path.iterdir())


def test_gif_is_written(tmp_path):
    sink = GifSink(tmp_path / "a.gif", 64, 48, 10)
    for i, f in frames(4):
        sink.write(i, f)
    sink.close()
    assert len(list(iio.imiter(tmp_path / "a.gif"))) == 4


def test_abort_keeps_an_earlier_good_file_and_leaves_no_temp(tmp_path):
    path = tmp_path / "v.mp4"
    path.write_bytes(b"an earlier good render")
    sink = Mp4Sink(path, 64, 48, 24, crf=18, preset="ultrafast")
    for i, f in frames(3):
        sink.write(i, f)
    sink.abort()
    assert path.read_bytes() == b"an earlier good render"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]


def test_ffmpeg_failure_reports_ffmpeg_own_words(tmp_path):
    path = tmp_path / "v.mp4"
    sink = Mp4Sink(path, 64, 48, 24, crf=18, preset="ultrafast")
    wrong = np.zeros((10, 10, 4), dtype=np.uint8)  # too short for a frame: ffmpeg sees a stub
    sink.write(0, wrong)
    sink.process.stdin.close()
    sink.process.wait()
    with pytest.raises(EncoderError, match="ffmpeg"):
        sink.close()
    assert not path.exists()
    assert not list(tmp_path.iterdir())


def test_unknown_output_type_is_a_clear_error(tmp_path):
    with pytest.raises(SceneError, match="unknown output type"):
        open_sink(tmp_path / "x.avi", 64, 48, 30)
    with pytest.raises(SceneError, match="'#'"):
        PngSequence(tmp_path / "x.png")


def test_mp4_colours_survive_the_trip_and_are_tagged_bt709(tmp_path):
    import subprocess

    import imageio_ffmpeg

    colours = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [230, 140, 60], [40, 60, 200]])
    sink = Mp4Sink(tmp_path / "c.mp4", 64, 64, 30, 0, "veryfast")
    for i, c in enumerate(colours):
        f = np.full((64, 64, 4), 255, dtype=np.uint8)
        f[..., :3] = c
        sink.write(i, f)
    sink.close()
    decoded = [d[16:48, 16:48].reshape(-1, 3).mean(0) for d in iio.imiter(tmp_path / "c.mp4")]
    # Through BT.709 limited-range YUV and back: within 3 of 255 steps (a BT.601/709 mix-up is
    # ~20 steps off on saturated colours).
    assert np.abs(np.array(decoded) - colours).max() <= 3
    probe = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(tmp_path / "c.mp4")],
        capture_output=True,
        text=True,
    )
    assert "yuv420p(tv, bt709" in probe.stderr
