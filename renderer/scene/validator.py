"""The scene's validator: pydantic builds it from model.py, and it is kept between runs.

Building it imports most of pydantic and walks every field of the model: about a third of a
second of every command's start, for a result that changes only with model.py or pydantic. So
the built validator (pydantic-core's, which pickles as its core schema) is kept in the cache
folder, keyed by the sources and versions it is made from, and read back by an unpickler that
knows only the validator and the model's own classes and functions: a file planted there cannot
run code, and one that is damaged or stale is rebuilt.
"""

from __future__ import annotations

import functools
import importlib.util
import io
import pickle
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic_core import SchemaValidator
from pydantic_core import __version__ as pydantic_core_version

from renderer.resources import cache_path, read_bounded, store
from renderer.scene import model

if TYPE_CHECKING:
    from pydantic.plugin._schema_validator import PluggableSchemaValidator


MAX_BYTES = 64 << 20  # a kept validator is ~1 MB: past this, not one


@functools.cache
def scene_validator() -> SchemaValidator | PluggableSchemaValidator:
    """The Scene's validator: the one an earlier run kept, else built by pydantic (and kept)."""
    try:
        path: Path | None = cache_path("validators", _key(), ".pickle")
    except Exception:  # no folder to keep it in (no home), a source unreadable: not kept
        path = None
    if path is not None:
        try:
            return _read(read_bounded(path, MAX_BYTES))
        except Exception:  # missing, damaged, a link, a FIFO, another model's: built again
            pass
    import pydantic

    validator = pydantic.TypeAdapter(model.Scene).validator
    if path is not None and isinstance(validator, SchemaValidator):  # not a plugin's wrapper
        try:
            data = pickle.dumps(validator, protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError):  # e.g. a lambda as a Check
            return validator
        store(path, data)
    return validator


def _key() -> bytes:
    """What the validator is made from: the scene room and the shared modules (all that model.py
    may import from cappa, tests/test_layout.py), pydantic (its version file, read without
    importing it), annotated_types (the bounds), pydantic-core and Python."""
    here = Path(__file__).resolve().parent
    shared = [here.parent / f"{name}.py" for name in ("errors", "notices", "resources")]
    sources = [*sorted(here.glob("*.py")), *shared]
    for package, name in (("pydantic", "version.py"), ("annotated_types", "__init__.py")):
        spec = importlib.util.find_spec(package)
        if spec and spec.submodule_search_locations:
            sources.append(Path(list(spec.submodule_search_locations)[0]) / name)
    versions = f"{pydantic_core_version} {sys.version}".encode()
    return b"\0".join([versions, *(p.read_bytes() for p in sources)])


_MODEL_NAMES = {
    name
    for name, value in vars(model).items()
    if getattr(value, "__module__", None) == model.__name__ and callable(value)
}


class _Unpickler(pickle.Unpickler):
    """Finds only pydantic-core's SchemaValidator and the model's classes and functions."""

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) == ("pydantic_core._pydantic_core", "SchemaValidator"):
            return SchemaValidator
        if module == model.__name__ and name in _MODEL_NAMES:
            return getattr(model, name)
        raise pickle.UnpicklingError(f"{module}.{name}: not part of a scene validator")


def _read(data: bytes) -> SchemaValidator:
    """A kept validator, if it is the Scene's: it must make the default Scene of no keys."""
    validator = _Unpickler(io.BytesIO(data)).load()
    if not isinstance(validator, SchemaValidator):
        raise pickle.UnpicklingError("not a SchemaValidator")
    if validator.validate_python({}) != model.Scene():
        raise pickle.UnpicklingError("not the Scene's validator")
    return validator
