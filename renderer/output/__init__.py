"""Output: formats, encoders, the commit step and manifests. Scene-agnostic."""
