"""The scene and its loading: dataclasses, YAML files, images they name, sweeps."""
