"""Everything that talks to OpenGL. Only gl.context creates a context."""
