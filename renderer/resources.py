"""Where the shaders, scenes and assets are, in a checkout and in an installed wheel alike."""

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
# An installed wheel carries them under renderer/_data; a checkout (or editable install) has them
# at the top level of the repository.
_ROOT = _PACKAGE / "_data" if (_PACKAGE / "_data").is_dir() else _PACKAGE.parent

GLSL_DIR = _ROOT / "glsl"
SCENES_DIR = _ROOT / "scenes"
ASSETS_DIR = _ROOT / "assets"
DEFAULT_SCENE = SCENES_DIR / "cappadocia.yaml"


def bundled_scenes() -> dict[str, Path]:
    """The scenes that come with cappa, by name (a file's stem): `cappa render NAME` finds them."""
    return {path.stem: path for path in sorted(SCENES_DIR.glob("*.yaml"))}


def find_asset(name: str, base_dir: Path | None) -> Path | None:
    """Resolve an asset path: absolute, else beside the scene file, else in the bundled assets."""
    path = Path(name).expanduser()
    if path.is_absolute():
        return path if path.is_file() else None
    for folder in (base_dir, ASSETS_DIR):
        if folder is not None and (folder / path).is_file():
            return (folder / path).resolve()
    return None
