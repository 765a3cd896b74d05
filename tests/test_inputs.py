"""Command-line inputs other than the scene: output templates and matrix values, shards and
scheduler addresses. Each bad one is one line (a SceneError: exit 2), never a traceback."""

from __future__ import annotations

from pathlib import PurePosixPath

import pytest

from cli.batch import parse_shard
from renderer.batch.dask_address import scheduler_address
from renderer.batch.variants import MAX_SPEC_NUMBER, format_template
from renderer.errors import SceneError
from renderer.scene.load import load_scene_text

SCENE = load_scene_text("name: cappa\nseed: 42\n")


def fmt(template: str, values=None) -> str:
    return format_template(template, values or {}, SCENE, 3)


def refused(template: str, values=None) -> str:
    with pytest.raises(SceneError) as info:
        fmt(template, values)
    message = str(info.value)
    assert "\n" not in message and len(message) < 400, message
    return message


@pytest.mark.parametrize(
    "template",
    [
        "{seed:>9999999999}",
        "{seed:>65}",
        "{seed:.99999}",
        "{sun.intensity:.65f}",
        "{index:0" + "9" * 5000 + "}",  # no int() of 5,000 digits either
        "{seed:,>1000000d}",
    ],
)
def test_format_widths_and_precisions_are_capped(template):
    assert f"at most {MAX_SPEC_NUMBER}" in refused(f"out/{template}.mp4")


def test_widths_within_the_cap_work():
    assert fmt("{seed:0>6}-{seed:06d}-{sun.intensity:.2f}") == "000042-000042-2.20"
    assert fmt("{seed:>64}") == "_42"  # the spaces of the padding made safe


@pytest.mark.parametrize(
    "template, says",
    [
        ("{name:d}", "cannot format 'cappa' with 'd'"),
        ("{seed:s}", "cannot format 42 with 's'"),
        ("{sun.intensity:x}", "with 'x'"),
        ("{output.fxaa:%Y}", "with '%Y'"),
        ("{colour}", "neither a --matrix key nor a scene field"),
        ("{seed!r}", "neither"),
        ("{}", "neither"),
        ("{seed", "a lone '{'"),
        ("seed}", "a lone '{' or '}'"),
        ("{balloons.envelope_textures.99999999999999999999}", "neither"),
    ],
)
def test_format_errors_are_one_line(template, says):
    assert says in refused(f"out/{template}.mp4")


def test_a_list_is_formatted_item_by_item():
    assert fmt("{sun.color:.2f}") == "1.00-0.62-0.32"


@pytest.mark.parametrize(
    "value", ["..", ".", "../../etc", "a/../../b", "/abs/path", ".hidden", "a\\b", "~", "x" * 100]
)
def test_a_substituted_value_cannot_make_or_leave_a_folder(value):
    out = PurePosixPath(fmt("out/sweep/{name}-{index}.mp4", {"name": value}))
    assert out.parent == PurePosixPath("out/sweep"), out
    assert not out.name.startswith(".") and ".." not in out.parts
    # a whole path component of dots is kept: '..' is refused by the containment check
    # (tests/test_batch.py), '.' stays in the folder
    assert fmt("out/{name}/v.mp4", {"name": value}).count("/") == 2 or value in ("..", ".")


def test_a_value_too_long_for_a_file_name_is_refused():
    assert "at most 128" in refused("out/{name}.mp4", {"name": "x" * 200})


def test_a_matrix_value_is_yaml_within_the_same_limits():
    bomb = "[" * 100 + "]" * 100
    assert "nested deeper" in refused("out/{v}.mp4", {"v": bomb})


@pytest.mark.parametrize(
    "shard",
    [
        "١/٢",
        "²/4",
        "1/٤",
        "1/4x",
        "1//4",
        "-1/4",
        "1/-4",
        "1.0/4",
        "0x1/4",
        "1/" + "9" * 5000,
        "99999999/99999999",
        "1\n/4",
        "",
    ],  # fmt: skip
)
def test_bad_shards_are_one_line(shard):
    if not shard:
        assert parse_shard(shard, None, None) is None  # no --shard at all
        return
    with pytest.raises(SceneError) as info:
        parse_shard(shard, None, None)
    message = str(info.value)
    assert message.startswith("--shard ") and "\n" not in message and len(message) < 120


@pytest.mark.parametrize("shard, expected", [("1/4", (1, 4)), (" 2 / 3 ", (2, 3)), ("7/7", (7, 7))])
def test_good_shards(shard, expected):
    assert parse_shard(shard, None, None) == expected


@pytest.mark.parametrize("raw", ["٣", "²", "-1", "4", "1e3", "", "9" * 5000, None])
def test_a_bad_shard_index_from_the_environment_is_one_line(monkeypatch, raw):
    if raw is None:
        monkeypatch.delenv("SHARD_I", raising=False)
    else:
        monkeypatch.setenv("SHARD_I", raw)
    with pytest.raises(SceneError) as info:
        parse_shard(None, "SHARD_I", 4)
    assert "$SHARD_I" in str(info.value) and len(str(info.value)) < 120
    monkeypatch.setenv("SHARD_I", "3")
    assert parse_shard(None, "SHARD_I", 4) == (4, 4)


@pytest.mark.parametrize(
    "address",
    [
        "tcp://",
        "foo://host:8786",
        "tcp://host:99999",
        "tcp://host:0",
        "tcp://host:abc",
        "tcp://h o s t:8786",
        "tcp://host:٨٧٨٦",
        "tcp://[::1",
        "tcp://host:8786/x",
        ":8786",
        "tcp://host:8786\n",
        "a" * 300,
        "tcp://-host:1",
        "tcp://host..x:1",
    ],  # fmt: skip
)
def test_bad_scheduler_addresses_are_one_line(address):
    for flag, env, origin in ((address, None, "--scheduler"), (None, address, "$DASK_")):
        with pytest.raises(SceneError) as info:
            scheduler_address(flag, env)
        message = str(info.value)
        assert message.startswith(origin) and "\n" not in message and len(message) < 200


@pytest.mark.parametrize(
    "address",
    [
        "tcp://127.0.0.1:8786",
        "localhost:8786",
        "tls://scheduler.example.org:8786",
        "tcp://[::1]:8786",
        "dask-scheduler",
        "ws://host_1:80",
    ],  # fmt: skip
)
def test_good_scheduler_addresses(address):
    assert scheduler_address(address, None) == address
    assert scheduler_address(None, address) == address


def test_no_scheduler_says_how_to_give_one():
    with pytest.raises(SceneError, match="needs --scheduler ADDRESS"):
        scheduler_address(None, None)


@pytest.mark.cli
def test_the_cli_refuses_a_bad_address_and_shard_with_one_line_at_once():
    from tests.conftest import cappa

    for args in (["--executor", "dask", "--scheduler", "tcp://host:99999"], ["--shard", "١/٢"]):
        result = cappa("render", "scenes/cappadocia.yaml", "--frames", "2", *args, timeout=60)
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2 and len(lines) == 1, result.stderr
        assert args[-2] in lines[0] and "Traceback" not in result.stderr


def test_a_sweep_too_big_to_plan_is_refused_before_loading_any_variant():
    from renderer.batch.jobs import SceneSource
    from renderer.batch.variants import parse_axis, plan
    from renderer.resources import DEFAULT_SCENE

    axes = [
        parse_axis("seed=" + ",".join(map(str, range(200)))),
        parse_axis("sun.azimuth=" + ",".join(map(str, range(51)))),
    ]
    with pytest.raises(SceneError, match="200 x 51 = 10200 variants; at most 10000"):
        plan(SceneSource.from_path(DEFAULT_SCENE), axes, "out/{seed}-{sun.azimuth}.mp4")
