"""cappa's renderer: scene files, motion, GPU passes and output sinks."""

__version__ = "0.1.0"
