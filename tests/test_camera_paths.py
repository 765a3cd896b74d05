"""Camera paths: each pose at chosen times against its definition, keys passed through with a
continuous velocity, a chase steadier than the balloon, bad paths refused on their line."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.errors import SceneError
from renderer.frame.camera import direction_from_angles
from renderer.frame.camera_paths import CLEARANCE, camera_at, keyframe_pose, path_pose
from renderer.frame.motion import fleet
from renderer.frame.state import frame_state
from renderer.frame.terrain_data import height_field
from renderer.resources import DEFAULT_SCENE
from renderer.scene.load import load_scene_text
from tests.conftest import tiny

KEYS = """
camera:
  keyframes:
    - {time: 0, position: [0, 40, -90], target: [0, 25, 0], fov: 40}
    - {time: 4, position: [40, 35, -60], target: [5, 25, 0], fov: 50, easing: ease-out}
    - {time: 7, position: [60, 30, 0], target: [0, 28, 10], fov: 45}
    - {time: 12, position: [30, 45, 50], target: [0, 25, 0], fov: 40, easing: ease-in-out}
    - {time: 15, position: [-20, 40, 60], target: [0, 30, 0], fov: 35}
"""


def scene_with(camera_yaml: str, *overrides: str):
    text = DEFAULT_SCENE.read_text() + camera_yaml
    return tiny(*overrides, text=text)


def test_a_fixed_camera_is_where_the_file_puts_it_at_every_time():
    scene = tiny("camera={position: [10, 50, -80], target: [0, 20, 0], fov: 50}")
    for t in (0.0, 3.7, 200.0):
        cam = frame_state(scene, t).camera
        assert cam.position.tolist() == [10, 50, -80] and cam.target.tolist() == [0, 20, 0]
        assert cam.fov == 50


def test_an_orbit_circles_its_centre_at_its_speed_looking_at_it():
    scene = tiny("camera.orbit={radius: 70, height: 6, speed: 9, start: 30}")
    b = scene.balloons
    centre = np.array([b.center[0], sum(b.height) / 2, b.center[1]])
    for t in (0.0, 5.0, 40.0):
        pose = path_pose(scene, t)
        offset = pose.position - centre
        assert np.hypot(offset[0], offset[2]) == pytest.approx(70) and offset[1] == pytest.approx(6)
        # at start + speed·t degrees from the side away from the sun
        away = -direction_from_angles(scene.sun.azimuth + 30 + 9 * t, 0.0)
        assert np.allclose(offset[[0, 2]] / 70, away[[0, 2]])
        assert np.allclose(pose.target, centre) and pose.fov == 45


def test_a_dolly_eases_from_its_first_pose_to_its_last_within_its_span():
    scene = scene_with(
        """
camera:
  dolly:
    start: {position: [0, 40, -90], target: [0, 20, 0], fov: 40}
    end: {position: [60, 30, -30], target: [10, 25, 0], fov: 50}
    span: [2, 6]
"""
    )
    a, b = np.array([0, 40, -90.0]), np.array([60, 30, -30.0])
    eased = {0.0: 0.0, 2.0: 0.0, 3.0: 3 / 16 - 2 / 64, 4.0: 0.5, 6.0: 1.0, 9.0: 1.0}
    for t, h in eased.items():
        pose = path_pose(scene, t)  # ease-in-out: h = 3u² - 2u³
        assert np.allclose(pose.position, a + h * (b - a)), t
        assert pose.fov == pytest.approx(40 + 10 * h)


@pytest.mark.parametrize("easing, speed_at_start, speed_at_end", [
    ("linear", 1, 1), ("ease-in", 0, 1), ("ease-out", 1, 0), ("ease-in-out", 0, 0),
])  # fmt: skip
def test_a_dollys_easing_starts_and_ends_its_move_at_rest_where_it_says(
    easing, speed_at_start, speed_at_end
):
    scene = scene_with(
        "camera:\n  dolly:\n    start: {position: [0, 40, -90]}\n"
        f"    end: {{position: [40, 40, -90]}}\n    span: [0, 4]\n    easing: {easing}\n"
    )

    def x(t: float) -> float:
        return float(path_pose(scene, t).position[0])

    dt = 1e-4
    straight = 40 / 4
    assert (x(dt) - x(0)) / dt == pytest.approx(speed_at_start * straight, abs=0.01)
    assert (x(4) - x(4 - dt)) / dt == pytest.approx(speed_at_end * straight, abs=0.01)


def test_keyframes_pass_through_their_keys_with_a_continuous_velocity_and_hold_outside():
    scene = scene_with(KEYS)
    keys = scene.camera.keyframes
    for key in keys:
        pose = keyframe_pose(keys, key.time)
        assert np.allclose(pose.position, key.position) and np.allclose(pose.target, key.target)
        assert pose.fov == pytest.approx(key.fov)
    dt = 1e-5
    for key in keys:
        t = key.time

        def row(s: float) -> np.ndarray:
            return np.r_[keyframe_pose(keys, s).position, keyframe_pose(keys, s).target]

        before = (row(t) - row(t - dt)) / dt
        after = (row(t + dt) - row(t)) / dt
        assert np.allclose(before, after, atol=2e-3), (t, before, after)

    # at rest where a move eases, and before the first key; at speed through linear keys
    def speed(t: float) -> float:
        step = keyframe_pose(keys, t + dt).position - keyframe_pose(keys, t).position
        return float(np.linalg.norm(step)) / dt

    assert speed(keys[0].time) == pytest.approx(0, abs=1e-3)  # the first pose holds before
    assert speed(keys[2].time) == pytest.approx(0, abs=1e-3)  # after key 1's ease-out
    assert speed(keys[3].time) == pytest.approx(0, abs=1e-3)  # key 3 eases in
    assert speed(keys[1].time) > 1  # linear keys pass at speed
    assert np.allclose(keyframe_pose(keys, -5).position, keys[0].position)
    assert np.allclose(keyframe_pose(keys, 99).position, keys[-1].position)


def test_a_followed_balloon_is_looked_at_and_the_camera_moves_less_than_its_bob():
    scene = tiny("camera.follow={balloon: 3}", "balloons.waypoints.every=0")
    f = fleet(scene)
    times = np.linspace(0, 30, 121)
    here = np.array([f.position_of(3, t) for t in times])
    cams = np.array([camera_at(scene, t, 16 / 9).position for t in times])
    for t, balloon in zip(times[::20], here[::20], strict=True):
        assert np.allclose(camera_at(scene, t, 16 / 9).target, balloon)
    # the balloon's height is its circle's plus the bob: the camera's is smoothed
    bob = f.of_balloon[3].bob
    row = int(np.searchsorted(f.of_balloon[3].indices, 3))
    amplitude = bob.amplitude[row]
    assert np.ptp(here[:, 1]) == pytest.approx(2 * amplitude, rel=0.05)
    assert np.ptp(cams[:, 1]) < 0.5 * np.ptp(here[:, 1])


def test_a_camera_under_the_ground_is_lifted_above_it_with_a_warning(capsys):
    scene = tiny("camera={position: [0, -50, -10], target: [0, 0, 0]}")
    cam = camera_at(scene, 0.0, 16 / 9)
    ground = height_field(scene.terrain, scene.seed).world_height(0.0, -10.0)
    assert cam.position[1] == pytest.approx(float(ground) + CLEARANCE)
    assert "lifted" in capsys.readouterr().err


def error_of(camera_yaml: str, *overrides: str) -> str:
    with pytest.raises(SceneError) as info:
        load_scene_text(camera_yaml, list(overrides), source="s.yaml")
    return str(info.value)


@pytest.mark.parametrize(
    "text, says",
    [
        ("camera:\n  follow: {balloon: 9}\n", "s.yaml:2: camera.follow.balloon: balloon 9 does"),
        (
            "camera:\n  keyframes:\n    - {time: 2, position: [0, 9, 9]}\n"
            "    - {time: 1, position: [0, 9, 8]}\n",
            "s.yaml:4: camera.keyframes[1].time: 1 s is not after keyframes[0] at 2 s",
        ),
        (
            "camera:\n  keyframes:\n    - {time: 2, position: [0, 9, 9]}\n"
            "    - {time: 2, position: [0, 9, 8]}\n",
            "camera.keyframes[1].time: 2 s is not after",
        ),
        (
            "camera:\n  keyframes:\n    - {time: 2, position: [0, 9, 9], target: [0, 9, 9]}\n",
            "s.yaml:3: camera.keyframes[0]: Value error, target [0.0, 9.0, 9.0] is the position",
        ),
        (
            "camera:\n  dolly:\n    start: {position: [1, 2, 3], target: [1, 2, 3]}\n"
            "    end: {position: [0, 9, 8]}\n",
            "camera.dolly.start",
        ),
        ("camera:\n  orbit: {}\n  position: [0, 9, 9]\n", "position and orbit both given"),
        ("camera:\n  fov: 40\n", "none of them given"),
        ("camera:\n  orbit: {speed: 400}\n", "camera.orbit.speed"),
    ],
)
def test_bad_paths_are_refused_on_their_line(text, says):
    message = error_of(text)
    assert says.replace("Value error, ", "") in message and "\n" not in message, message


@pytest.mark.slow
@pytest.mark.gl
@pytest.mark.parametrize("name", ["orbit", "dolly", "follow", "keyframes"])
def test_each_camera_scene_renders_its_path_and_the_camera_moves(ctx, name):
    from renderer.gl.renderer import Renderer
    from renderer.resources import bundled_scenes
    from renderer.scene.load import load_scene

    scene = load_scene(bundled_scenes()[name], ["output.width=160", "output.height=90"])
    assert getattr(scene.camera, name) is not None
    renderer = Renderer(ctx, scene)
    last = scene.output.frames - 1
    states = [frame_state(scene, scene.frame_time(k), k) for k in (0, last // 2, last)]
    frames = [renderer.render(s).copy() for s in states]
    for pixels in frames:  # a picture: land and sky, neither black nor washed out
        assert 40 < pixels[..., :3].mean() < 230 and pixels[..., :3].std() > 8
    moved = [np.linalg.norm(states[0].camera.position - s.camera.position) for s in states[1:]]
    assert min(moved) > 1.0 and not np.array_equal(frames[0], frames[2])


@pytest.mark.cli
@pytest.mark.parametrize("name", ["orbit", "follow"])
def test_a_moving_camera_clip_in_shards_and_parts_is_the_full_run_byte_for_byte(tmp_path, name):
    from tests.conftest import SMALL, cappa

    common = [name, *SMALL, "--frames", 6, "output.fps=2"]  # 2.5 s: the camera moves
    runs = {"full": [], "range": ["--frame-range", "3-5"], "shard": ["--shard", "2/2"]}
    for run, extra in runs.items():
        result = cappa("render", *common, *extra, "-o", tmp_path / run / "f_#.png")
        assert result.returncode == 0, result.stderr
    full = sorted((tmp_path / "full").glob("*.png"))
    assert len(full) == 6 and full[0].read_bytes() != full[-1].read_bytes()
    for run in ("range", "shard"):
        for k in (3, 4, 5):
            part = (tmp_path / run / f"f_{k}.png").read_bytes()
            assert part == (tmp_path / "full" / f"f_{k}.png").read_bytes(), (run, k)
    still = tmp_path / "still.png"
    assert cappa("still", *common, "--frame", 4, "-o", still).returncode == 0
    assert np.array_equal(_pixels(still), _pixels(tmp_path / "full" / "f_4.png"))


def _pixels(path):
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"))
